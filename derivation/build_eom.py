"""Write the generated equation-of-motion modules of the ``bicycle`` package.

Usage::

    python derivation/build_eom.py [--out DIR]

writes ``_whipple_generated.py`` and ``native/whipple_generated.c`` (``.h``),
the same expressions in Python and in C (from ``derivation/whipple.py``), and
``_seed_generated.py`` (from ``derivation/seed.py``) into DIR (default:
``fmu_src/bicycle``).  The committed modules must equal what this script
writes; ``tests/test_generated.py`` checks it.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import sympy as sm
import sympy.physics.mechanics as me

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from codegen import Function, generate_module, generate_modules  # noqa: E402

DEFAULT_OUT = HERE.parent / "fmu_src" / "bicycle"


def whipple_module() -> str:
    """Source text of ``_whipple_generated.py``."""
    return whipple_sources()[0]


def whipple_sources() -> tuple[str, str, str]:
    """Source texts of ``_whipple_generated.py``, ``native/whipple_generated.c`` and ``.h``."""
    import whipple

    d = whipple.derive()
    q_names = ["yaw", "roll", "pitch", "steer", "chi_r", "chi_f"]
    u_names = ["u_roll", "u_steer", "u_rear", "u_yaw", "u_pitch", "u_front"]
    q = sm.symbols(q_names, real=True)
    u = sm.symbols(u_names, real=True)
    sub = dict(zip(d.q, q)) | dict(zip(d.u, u))

    def s(expr: sm.Basic) -> sm.Basic:
        return me.msubs(expr, sub)

    yaw, roll, pitch, steer = q[:4]
    inputs = whipple.INPUT_SYMBOLS
    mass = s(d.mass_matrix)
    upper = [mass[i, j] for i in range(6) for j in range(i, 6)]
    functions = [
        Function("holonomic", [roll, pitch, steer],
                 [s(d.holonomic), s(d.holonomic_dpitch)],
                 "Height of the front contact point above the ground and its pitch derivative."),
        Function("constraint", [roll, pitch, steer], list(s(d.constraint)),
                 "Front-contact velocity constraint matrix A (3 x 6, row-major): A u = 0."),
        Function("dynamics", [roll, pitch, steer, *u, *inputs],
                 [*s(d.constraint_dot_u), *upper, *s(d.forcing)],
                 "A'u (3), the upper triangle of the mass matrix M (21, row-major) and the\n"
                 "forcing F (6) of Kane's equations M u' = F before the front-contact\n"
                 "constraints are imposed."),
        Function("energy", [roll, pitch, steer, *u],
                 [s(d.kinetic_energy), s(d.potential_energy)],
                 "Kinetic and potential energy (potential zero with all mass centres on the ground)."),
        Function("front_contact", [yaw, roll, pitch, steer], list(s(d.front_contact)),
                 "Front contact point (X, Y) relative to the rear contact point, inertial axes."),
        Function("mass_centres", [yaw, roll, pitch, steer], list(s(d.mass_centres)),
                 "Mass centres (X, Y, Z) of rear wheel, rear frame, front frame, front wheel,\n"
                 "relative to the rear contact point, inertial axes (12 values)."),
    ]
    header = ("Nonlinear Carvallo-Whipple bicycle: Kane's equations, generated code.\n\n"
              "Derived by derivation/whipple.py (sympy.physics.mechanics); the arguments\n"
              "are the paper's coordinates (radians), generalized speeds\n"
              "u = (roll rate, steer rate, rear wheel rate, yaw rate, pitch rate,\n"
              "front wheel rate) and inputs (steer torque, roll torque, drive torque,\n"
              "lateral force).  ``k`` is the tuple returned by ``constants(p)``, p being\n"
              "the 26 Meijaard (2007) parameters in bicycle.parameters order.")
    return generate_modules(header, whipple.PARAMETER_SYMBOLS, functions, "whipple")


def seed_module() -> str:
    """Source text of ``_seed_generated.py`` (the paper's zero-caster model)."""
    import seed

    eq = seed.equations_of_motion()
    roll, steer, u_roll, u_rear, u_steer = sm.symbols("roll steer u_roll u_rear u_steer", real=True)
    sub = {seed.alpha: roll, seed.psi: steer, seed.alphad: u_roll, seed.chid: u_rear,
           seed.psid: u_steer}

    def s(expr: sm.Basic) -> sm.Basic:
        return expr.subs(sub)

    mass = eq.mass_matrix
    upper = [s(mass[i, j]) for i in range(3) for j in range(i, 3)]
    speeds = [roll, steer, u_roll, u_rear, u_steer]
    functions = [
        Function("dynamics", [*speeds, *seed.INPUT_SYMBOLS],
                 [*upper, *(s(f) for f in eq.forcing)],
                 "The upper triangle of the mass matrix M (6, row-major) and the forcing F (3)\n"
                 "of M r'' = F, r = (roll, rear wheel angle, steer)."),
        Function("energy", speeds, [s(eq.kinetic_energy), s(eq.potential_energy)],
                 "Kinetic and potential energy on the constraints (potential zero with all\n"
                 "mass centres on the ground)."),
    ]
    header = ("Frosali-Ricci zero-caster bicycle (the paper's section 9), generated code.\n\n"
              "Derived by derivation/seed.py (constrained Lagrangian, nonholonomic Lagrange\n"
              "equations with the paper's constraints (11)).  Arguments: roll and steer [rad],\n"
              "base speeds u_roll, u_rear (rear wheel rate chi', forward speed R chi'), u_steer\n"
              "[rad/s], inputs steer, roll and drive torque [N m].  ``k`` is the tuple returned\n"
              "by ``constants(p)``, p being the FrosaliRicciParameters fields in order\n"
              "(R, Rf, l, h, d, eps, m1..m4, I1..I8, g; Rf, d and eps are not used: the model\n"
              "assumes Rf = R, d = 0, eps = 0).")
    return generate_module(header, seed.PARAMETER_SYMBOLS, functions)


def main(argv: list[str] | None = None) -> int:
    """Write the generated modules."""
    if os.environ.get("PYTHONHASHSEED") != "0":
        # sympy's output order can depend on string hashing: fix it, so that
        # the generated text is reproducible (tests/test_generated.py).
        env = dict(os.environ, PYTHONHASHSEED="0")
        args = sys.argv[1:] if argv is None else argv
        os.execve(sys.executable, [sys.executable, __file__, *args], env)  # noqa: S606 - re-run itself
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output directory")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    python, c_source, c_header = whipple_sources()
    (args.out / "_whipple_generated.py").write_text(python)
    (args.out / "native").mkdir(exist_ok=True)
    (args.out / "native" / "whipple_generated.c").write_text(c_source)
    (args.out / "native" / "whipple_generated.h").write_text(c_header)
    (args.out / "_seed_generated.py").write_text(seed_module())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
