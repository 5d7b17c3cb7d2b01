"""The peer of benchmarks/speed.py: the same Whipple model through pydy's Cython backend.

Runs in the peer's own virtual environment (pydy, cython, sympy, scipy), never
the project's: ``python benchmarks/_pydy_peer.py STATE_JSON`` prints one JSON
line with the peer's right-hand side at the given state, its least cost (of repeated runs), and
a 10 s scipy DOP853 ride.

The model is derivation/whipple.py's Kane equations M u' = F (rear rolling in
the speeds) with the three front-contact constraints A u = 0 imposed at the
acceleration level by multipliers: pydy's ODE function solves the 9 x 9 system
[[M, A^T], [A, 0]] [u'; lambda] = [F; -A'u] (the multipliers ride along as
extra "speeds"), and integrates x, y, yaw, roll, pitch, steer and the wheel
angles from the speeds.  At a consistent state its accelerations are the
project's.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import sympy as sm
import sympy.physics.mechanics as me
from pydy.codegen.ode_function_generators import generate_ode_function
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "derivation"))
import whipple


def build() -> tuple[object, int]:
    d = whipple.derive()
    yaw, roll, pitch, steer, chi_r, chi_f = d.q
    x, y = me.dynamicsymbols("x y")
    lam = me.dynamicsymbols("lambda1:4")
    speeds = [*d.u, *lam]
    n = len(d.u)
    mass = sm.zeros(n + 3, n + 3)
    mass[:n, :n] = d.mass_matrix
    mass[:n, n:] = d.constraint.T
    mass[n:, :n] = d.constraint
    forcing = sm.Matrix([*d.forcing, *(-d.constraint_dot_u)])
    u_roll, u_steer, u_rear, u_yaw, u_pitch, u_front = d.u
    v = d.rear_contact_speed
    coordinates = [x, y, yaw, roll, pitch, steer, chi_r, chi_f]
    derivatives = sm.Matrix([v * sm.cos(yaw), v * sm.sin(yaw), u_yaw, u_roll, u_pitch, u_steer, u_rear,
                             u_front])
    constants = [*whipple.PARAMETER_SYMBOLS, *whipple.INPUT_SYMBOLS]
    rhs = generate_ode_function(forcing, coordinates, speeds, constants, mass_matrix=mass,
                                coordinate_derivatives=derivatives, generator="cython")
    return rhs, len(coordinates)


def main() -> int:
    request = json.loads(Path(sys.argv[1]).read_text())
    t0 = time.perf_counter()
    rhs, nq = build()
    built = time.perf_counter() - t0
    p = np.array(request["parameters"] + [0.0, 0.0, 0.0, 0.0])
    state = np.array(request["state"] + [0.0, 0.0, 0.0])  # the multipliers' "speeds"
    f = np.array(rhs(state, 0.0, p))  # the generated function reuses its output array
    times = []
    for _ in range(7):
        t = time.perf_counter()
        for _ in range(2000):
            rhs(state, 0.0, p)
        times.append((time.perf_counter() - t) / 2000)
    ride_start = np.array(request["ride"] + [0.0, 0.0, 0.0])
    ride_times, evaluations, final = [], 0, None
    for _ in range(5):
        t = time.perf_counter()
        sol = solve_ivp(lambda _t, s: rhs(s, 0.0, p), (0.0, 10.0), ride_start, method="DOP853",
                        rtol=request["rtol"], atol=request["atol"])
        ride_times.append(time.perf_counter() - t)
        evaluations, final = sol.nfev, sol.y[:, -1]
    print(json.dumps({
        "built_s": built, "rhs_s": min(times),
        "accelerations": [float(v) for v in f[nq:nq + 6]],
        "ride_s": min(ride_times), "ride_evaluations": int(evaluations),
        "ride_final_roll": float(final[3]), "ride_ok": bool(sol.success and math.isfinite(final[3])),
    }))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
