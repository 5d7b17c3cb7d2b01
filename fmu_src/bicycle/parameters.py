"""Parameter sets, and the ordered tables of parameters, states and inputs.

Two parameterisations of the same bicycle:

* :class:`BenchmarkParameters`: the 26 parameters of Meijaard, Papadopoulos,
  Ruina and Schwab (2007), Table 1, with Table 1's names (``lam`` is the
  steer-axis tilt lambda).  Inertia tensors are about each body's mass centre
  in Meijaard's axes (x forward, y right, z down, nominal configuration).
* :class:`FrosaliRicciParameters`: the notation of Frosali and Ricci, "A
  nonlinear mathematical model for a bicycle" (radii R, Rf, length l, steering
  half-length h, offset d, caster angle eps, masses m1..m4, inertias I1..I8),
  with a documented conversion to :class:`BenchmarkParameters`.

``PARAMETER_TABLE``, ``STATE_TABLE`` and ``INPUT_TABLE`` are the one ordered
list (name, unit, description) from which the equations of motion take their
argument order and the FMU adapters register their variables.
"""

from __future__ import annotations

import dataclasses
import json
import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "BOUNDS",
    "INPUT_BOUNDS",
    "INPUT_TABLE",
    "OUTPUT_TABLE",
    "PARAMETER_CONDITIONS",
    "PARAMETER_TABLE",
    "STATE_TABLE",
    "TRIANGLE_TOLERANCE",
    "BenchmarkParameters",
    "FrosaliRicciParameters",
    "InertiaWarning",
]

# (name, unit, description); order = argument order of the generated code.
PARAMETER_TABLE: tuple[tuple[str, str, str], ...] = (
    ("w", "m", "Wheelbase: distance between the wheel contact points, nominal configuration"),
    ("c", "m", "Trail: front contact behind the steer axis' ground point"),
    ("lam", "rad", "Steer-axis tilt from vertical (pi/2 minus head angle)"),
    ("g", "m/s2", "Gravitational acceleration"),
    ("rR", "m", "Rear wheel radius"),
    ("mR", "kg", "Rear wheel mass"),
    ("IRxx", "kg.m2", "Rear wheel moment of inertia about a diameter"),
    ("IRyy", "kg.m2", "Rear wheel moment of inertia about the axle"),
    ("xB", "m", "Rear frame (with rider) mass centre, forward of the rear contact"),
    ("zB", "m", "Rear frame (with rider) mass centre, vertical, positive down"),
    ("mB", "kg", "Rear frame (with rider) mass"),
    ("IBxx", "kg.m2", "Rear frame inertia, xx (Meijaard axes: x forward, y right, z down)"),
    ("IByy", "kg.m2", "Rear frame inertia, yy"),
    ("IBzz", "kg.m2", "Rear frame inertia, zz"),
    ("IBxz", "kg.m2", "Rear frame inertia, xz (tensor component)"),
    ("xH", "m", "Front frame (fork and handlebar) mass centre, forward of the rear contact"),
    ("zH", "m", "Front frame mass centre, vertical, positive down"),
    ("mH", "kg", "Front frame mass"),
    ("IHxx", "kg.m2", "Front frame inertia, xx (Meijaard axes)"),
    ("IHyy", "kg.m2", "Front frame inertia, yy"),
    ("IHzz", "kg.m2", "Front frame inertia, zz"),
    ("IHxz", "kg.m2", "Front frame inertia, xz (tensor component)"),
    ("rF", "m", "Front wheel radius"),
    ("mF", "kg", "Front wheel mass"),
    ("IFxx", "kg.m2", "Front wheel moment of inertia about a diameter"),
    ("IFyy", "kg.m2", "Front wheel moment of inertia about the axle"),
)

# What else must hold for a parameter, beyond its own bounds (what BenchmarkParameters checks across
# parameters); the FMUs' descriptions say it.
_TENSOR = ("with the other three: a positive definite inertia tensor whose principal moments meet the "
           "triangle inequality (within 10 %)")
_WHEEL = ("with the other: a wheel's principal moments meet the triangle inequality, the moment about the "
          "axle at most twice that about a diameter (within 10 %)")
PARAMETER_CONDITIONS: dict[str, str] = {
    "w": "longer than the trail |c|",
    "c": "|c| shorter than the front wheel radius rF and the wheelbase w (the trail)",
    "rF": "longer than the trail |c|",
    **dict.fromkeys(("IRxx", "IRyy", "IFxx", "IFyy"), _WHEEL),
    **dict.fromkeys(("IBxx", "IByy", "IBzz", "IBxz", "IHxx", "IHyy", "IHzz", "IHxz"), _TENSOR),
}

STATE_TABLE: tuple[tuple[str, str, str], ...] = (
    ("x", "m", "Rear contact point, inertial X (forward at zero yaw)"),
    ("y", "m", "Rear contact point, inertial Y (left)"),
    ("yaw", "rad", "Yaw angle theta of the rear frame heading, counter-clockwise from X seen from above"),
    ("roll", "rad", "Roll angle alpha of the rear frame, positive leaning left"),
    ("pitch", "rad", "Pitch angle mu of the rear frame, positive front end down (dependent)"),
    ("steer", "rad", "Steer angle psi about the steer axis, positive turning left"),
    ("rear_wheel_angle", "rad", "Rear wheel rotation relative to the rear frame, positive rolling forward"),
    ("front_wheel_angle", "rad",
     "Front wheel rotation relative to the front frame, positive rolling forward"),
    ("roll_rate", "rad/s", "Roll rate of the rear frame"),
    ("steer_rate", "rad/s", "Steer rate of the front frame relative to the rear frame"),
    ("rear_wheel_rate", "rad/s", "Rear wheel rotation rate relative to the rear frame"),
)

INPUT_TABLE: tuple[tuple[str, str, str], ...] = (
    ("steer_torque", "N.m",
     "Steer torque between rear and front frame, positive turning the front frame left"),
    ("roll_torque", "N.m", "Roll torque on the rear frame about the heading axis, positive leaning left"),
    ("drive_torque", "N.m", "Drive torque between rear frame and rear wheel, positive driving forward"),
    ("lateral_force", "N",
     "Horizontal force at the rear frame mass centre, perpendicular to the heading, positive left"),
)

# Physical bounds of the inputs (docs/parameters.md; min/max of Bicycle.fmu's inputs): a hundred
# times what a rider or a motor exerts.  At the bounds the bicycle falls within milliseconds, with
# a finite state; beyond them a step is refused, the state kept, with a message naming the input.
INPUT_BOUNDS: dict[str, tuple[float, float]] = {
    "steer_torque": (-1e4, 1e4), "roll_torque": (-1e4, 1e4), "drive_torque": (-1e4, 1e4),
    "lateral_force": (-1e5, 1e5),
}

# Quantities a simulation reports (bicycle.simulator.Simulator.outputs).
OUTPUT_TABLE: tuple[tuple[str, str, str], ...] = (
    ("x", "m", "Rear contact point, inertial X"),
    ("y", "m", "Rear contact point, inertial Y (left)"),
    ("yaw", "rad", "Yaw angle of the rear frame heading, counter-clockwise seen from above"),
    ("roll", "rad", "Roll angle of the rear frame, positive leaning left"),
    ("pitch", "rad", "Pitch angle of the rear frame from the nominal configuration, positive front down"),
    ("steer", "rad", "Steer angle about the steer axis, positive turning left"),
    ("rear_wheel_angle", "rad", "Rear wheel rotation relative to the rear frame, positive rolling forward"),
    ("front_wheel_angle", "rad",
     "Front wheel rotation relative to the front frame, positive rolling forward"),
    ("yaw_rate", "rad/s", "Yaw rate of the rear frame"),
    ("roll_rate", "rad/s", "Roll rate of the rear frame"),
    ("pitch_rate", "rad/s", "Pitch rate of the rear frame"),
    ("steer_rate", "rad/s", "Steer rate of the front frame relative to the rear frame"),
    ("rear_wheel_rate", "rad/s", "Rear wheel rotation rate relative to the rear frame"),
    ("speed", "m/s", "Forward speed of the rear contact point"),
    ("front_contact_x", "m", "Front contact point, inertial X"),
    ("front_contact_y", "m", "Front contact point, inertial Y"),
    ("kinetic_energy", "J", "Kinetic energy of the four bodies"),
    ("potential_energy", "J", "Gravitational potential energy (zero with every mass centre on the ground)"),
    ("fallen", "",
     "True once the bicycle has fallen (|roll| at the roll limit, |steer| at pi/2, or the rolling "
     "constraints singular); the simulation has ended there"),
)

_MASSES = ("mR", "mB", "mH", "mF")
_RADII = ("rR", "rF")

# Meijaard et al. (2007), Proc. R. Soc. A 463:1955-1982, doi:10.1098/rspa.2007.1857,
# Table 1: the benchmark bicycle.
_BENCHMARK = {
    "w": 1.02, "c": 0.08, "lam": math.pi / 10.0, "g": 9.81,
    "rR": 0.3, "mR": 2.0, "IRxx": 0.0603, "IRyy": 0.12,
    "xB": 0.3, "zB": -0.9, "mB": 85.0, "IBxx": 9.2, "IByy": 11.0, "IBzz": 2.8, "IBxz": 2.4,
    "xH": 0.9, "zH": -0.7, "mH": 4.0, "IHxx": 0.05892, "IHyy": 0.06, "IHzz": 0.00708,
    "IHxz": -0.00756,
    "rF": 0.35, "mF": 3.0, "IFxx": 0.1405, "IFyy": 0.28,
}

# Relative slack for the triangle inequalities (thin discs and rods sit on them).
_TRIANGLE_SLACK = 1e-12
# Every rigid body's principal moments obey the triangle inequalities, but the equations of motion
# do not need them (the mass matrix stays positive definite), and measured inertias miss them by
# measurement error: Moore's (2012) Browser rear frame by 2.3 %.  A violation up to this fraction
# of the largest principal moment is a warning; beyond it the set is refused.
TRIANGLE_TOLERANCE = 0.10

# Physical bounds (documented in docs/parameters.md, declared as min/max in Bicycle.fmu): beyond
# them a value is not a bicycle's and the equations lose meaning or overflow.
BOUNDS: dict[str, tuple[float, float]] = {
    "w": (0.1, 10.0), "rR": (0.01, 5.0), "rF": (0.01, 5.0), "g": (0.0, 100.0),
    # a steer axis within 4 degrees of horizontal no longer steers: released at a lean, the front
    # frame then swings about it so fast that the steps grind (docs/parameters.md)
    "lam": (-1.5, 1.5),
    **dict.fromkeys(("mR", "mB", "mH", "mF"), (0.0, 1e4)),
    **dict.fromkeys(("IRxx", "IRyy", "IBxx", "IByy", "IBzz", "IHxx", "IHyy", "IHzz", "IFxx", "IFyy"),
                    (0.0, 1e4)),
    **dict.fromkeys(("IBxz", "IHxz"), (-1e4, 1e4)),
    **dict.fromkeys(("xB", "zB", "xH", "zH"), (-100.0, 100.0)),
}


class InertiaWarning(UserWarning):
    """Measured principal moments that miss a triangle inequality, within TRIANGLE_TOLERANCE."""


def _check_finite(obj: Any) -> None:
    for field in dataclasses.fields(obj):
        value = getattr(obj, field.name)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            msg = f"{field.name} = {value!r}: must be a real number"
            raise ValueError(msg)  # noqa: TRY004 - the contract: ValueError naming the field
        if not math.isfinite(value):
            msg = f"{field.name} = {value!r}: must be finite"
            raise ValueError(msg)


def _check_positive(obj: Any, names: tuple[str, ...], what: str) -> None:
    for name in names:
        value = getattr(obj, name)
        if not value > 0.0:
            msg = f"{name} = {value!r}: {what} must be positive"
            raise ValueError(msg)


def _check_inertia(body: str, names: tuple[str, str, str, str],
                   ixx: float, iyy: float, izz: float, ixz: float) -> None:
    """Positive definiteness and triangle inequalities of [[ixx,0,ixz],[0,iyy,0],[ixz,0,izz]]."""
    nxx, nyy, nzz, nxz = names
    for name, value in ((nxx, ixx), (nyy, iyy), (nzz, izz)):
        if not value > 0.0:
            msg = (f"{name} = {value!r}: the {body} inertia tensor is not positive definite "
                   "(diagonal entries must be positive)")
            raise ValueError(msg)
    if nxz and not ixx * izz - ixz * ixz > 0.0:  # a wheel (no xz component): its diagonal suffices
        msg = (f"{nxz} = {ixz!r}: the {body} inertia tensor is not positive definite "
               f"({nxx}*{nzz} - {nxz}**2 = {ixx * izz - ixz * ixz!r} <= 0)")
        raise ValueError(msg)
    mean = 0.5 * (ixx + izz)
    half = math.hypot(0.5 * (ixx - izz), ixz)
    principal = sorted((mean + half, mean - half, iyy))
    violation = (principal[2] - principal[0] - principal[1]) / principal[2]
    if violation > _TRIANGLE_SLACK:
        fields = ", ".join(names) if nxz else ", ".join(names[:3])
        values = ", ".join(f"{v:g}" for v in (ixx, iyy, izz, ixz))
        moments = ", ".join(f"{v:.6g}" for v in principal)
        msg = (f"{fields} = ({values}): the {body} principal moments ({moments}) miss the triangle "
               f"inequality by {violation:.1%} of the largest (no rigid body has them)")
        if violation > TRIANGLE_TOLERANCE:
            msg += f"; refused beyond {TRIANGLE_TOLERANCE:.0%} (bicycle.parameters.TRIANGLE_TOLERANCE)"
            raise ValueError(msg)
        warnings.warn(msg + "; accepted as measurement error", InertiaWarning, stacklevel=4)


@dataclass(frozen=True)
class BenchmarkParameters:
    """The 26 parameters of the Carvallo-Whipple bicycle, Meijaard et al. (2007), Table 1.

    Lengths in m, masses in kg, inertias in kg m^2 about each body's mass
    centre in Meijaard's axes (x forward, y right, z down) in the nominal
    upright configuration; ``IRzz = IRxx`` and ``IFzz = IFxx`` (axisymmetric
    wheels).  Construction validates every value and raises ``ValueError``
    naming the offending field and its value.

    Parameters
    ----------
    w : float
        Wheelbase [m].
    c : float
        Trail [m].
    lam : float
        Steer-axis tilt lambda [rad], ``|lam| < pi/2``.
    g : float
        Gravitational acceleration [m/s^2], non-negative.
    rR, mR, IRxx, IRyy : float
        Rear wheel radius [m], mass [kg], inertias [kg m^2].
    xB, zB, mB, IBxx, IByy, IBzz, IBxz : float
        Rear frame (with rider) mass centre [m], mass [kg], inertia [kg m^2].
    xH, zH, mH, IHxx, IHyy, IHzz, IHxz : float
        Front frame (fork and handlebar) mass centre [m], mass [kg], inertia [kg m^2].
    rF, mF, IFxx, IFyy : float
        Front wheel radius [m], mass [kg], inertias [kg m^2].
    """

    w: float
    c: float
    lam: float
    g: float
    rR: float
    mR: float
    IRxx: float
    IRyy: float
    xB: float
    zB: float
    mB: float
    IBxx: float
    IByy: float
    IBzz: float
    IBxz: float
    xH: float
    zH: float
    mH: float
    IHxx: float
    IHyy: float
    IHzz: float
    IHxz: float
    rF: float
    mF: float
    IFxx: float
    IFyy: float

    def __post_init__(self) -> None:
        """Validate every field; raise ValueError naming the first offender."""
        _check_finite(self)
        _check_positive(self, _MASSES, "a mass")
        _check_positive(self, _RADII, "a wheel radius")
        _check_positive(self, ("w",), "the wheelbase")
        for name, (low, high) in BOUNDS.items():
            value = getattr(self, name)
            if not low <= value <= high:
                msg = f"{name} = {value!r}: outside the physical bounds [{low:g}, {high:g}] of a bicycle"
                raise ValueError(msg)
        for name, limit in (("rF", self.rF), ("w", self.w)):
            if not abs(self.c) < limit:
                msg = (f"c = {self.c!r}: the trail must be shorter than the front wheel radius and the "
                       f"wheelbase (|c| < {name} = {limit!r})")
                raise ValueError(msg)
        if not abs(self.lam) < 0.5 * math.pi:
            msg = f"lam = {self.lam!r}: the steer-axis tilt must lie in (-pi/2, pi/2)"
            raise ValueError(msg)
        if self.g < 0.0:
            msg = f"g = {self.g!r}: gravity must not be negative"
            raise ValueError(msg)
        _check_inertia("rear wheel", ("IRxx", "IRyy", "IRxx", ""),
                       self.IRxx, self.IRyy, self.IRxx, 0.0)
        _check_inertia("rear frame", ("IBxx", "IByy", "IBzz", "IBxz"),
                       self.IBxx, self.IByy, self.IBzz, self.IBxz)
        _check_inertia("front frame", ("IHxx", "IHyy", "IHzz", "IHxz"),
                       self.IHxx, self.IHyy, self.IHzz, self.IHxz)
        _check_inertia("front wheel", ("IFxx", "IFyy", "IFxx", ""),
                       self.IFxx, self.IFyy, self.IFxx, 0.0)

    @classmethod
    def benchmark(cls) -> BenchmarkParameters:
        """The benchmark bicycle of Meijaard et al. (2007), Table 1."""
        return cls(**_BENCHMARK)

    @classmethod
    def from_bicycleparameters(cls, name: str) -> BenchmarkParameters:
        """A bicycle Moore (2012) measured, by name, from the ``bicycleparameters`` package.

        ``name`` is one of ``bicycle.measured.MEASURED`` (e.g. ``"Browser"``);
        see :func:`bicycle.measured.measured`.
        """
        from ._moore2012 import measured_values

        return cls(**measured_values(name, cls.names()))

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """Field names in table order."""
        return tuple(name for name, _, _ in PARAMETER_TABLE)

    def as_tuple(self) -> tuple[float, ...]:
        """Values as floats in ``PARAMETER_TABLE`` order."""
        return tuple(float(getattr(self, name)) for name in self.names())

    def to_dict(self) -> dict[str, float]:
        """Values by name."""
        return dict(zip(self.names(), self.as_tuple()))

    def replace(self, **changes: float) -> BenchmarkParameters:
        """A copy with some values changed (validated again)."""
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> BenchmarkParameters:
        """Build from a mapping of all 26 names (``lambda`` accepted for ``lam``)."""
        values = dict(values)
        if "lambda" in values:
            if "lam" in values:
                msg = "give the steer-axis tilt once, as 'lam' or as 'lambda', not both"
                raise ValueError(msg)
            values["lam"] = values.pop("lambda")
        names = cls.names()
        unknown = sorted(set(values) - set(names))
        missing = [n for n in names if n not in values]
        if unknown:
            msg = f"unknown parameter(s): {', '.join(unknown)}"
            raise ValueError(msg)
        if missing:
            msg = f"missing parameter(s): {', '.join(missing)}"
            raise ValueError(msg)
        return cls(**values)

    def to_json(self, path: str | Path, description: str = "") -> None:
        """Write the set as JSON (``parameterization``, ``description``, ``values``)."""
        data = {"parameterization": "Meijaard2007", "description": description,
                "values": self.to_dict()}
        Path(path).write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")

    @classmethod
    def from_json(cls, path: str | Path) -> BenchmarkParameters:
        """Read a set written by :meth:`to_json` (or a flat mapping of the 26 values)."""
        try:
            data = json.loads(Path(path).read_text(encoding="utf-8"))
        except json.JSONDecodeError as err:
            msg = f"{path}: not valid JSON ({err})"
            raise ValueError(msg) from err
        if not isinstance(data, dict):
            msg = f"{path}: expected a JSON object"
            raise ValueError(msg)  # noqa: TRY004 - a malformed file is a bad value
        if "values" in data:
            kind = data.get("parameterization", "Meijaard2007")
            if kind != "Meijaard2007":
                msg = f"{path}: parameterization {kind!r} is not 'Meijaard2007'"
                raise ValueError(msg)
            data = data["values"]
        return cls.from_dict(data)


@dataclass(frozen=True)
class FrosaliRicciParameters:
    """The bicycle in the notation of Frosali and Ricci.

    Geometry (paper, section 2.2 and Figure 1): rear and front wheel radii
    ``R`` and ``Rf``; ``l`` the distance from the rear hub B to the point C
    where the rear-frame axis meets the steering axis; ``2 h`` the steering
    axis length; ``d`` the fork offset (front hub E perpendicular to the
    steering axis); ``eps`` the caster angle (steering axis tilted back from
    vertical).  The trail is ``Rf tan(eps) - d / cos(eps)``.

    Bodies, as the paper's Lagrangian (section 8) places them:

    * 1 rear wheel, mass ``m1`` at the rear hub B, inertia diag(I1, I2, I1)
      (``I2`` about the axle);
    * 2 rear frame, mass ``m2`` at the midpoint of BC, inertia
      diag(I3, I4, I4) about axes along BC, the axle, and their normal;
    * 3 front wheel, mass ``m3`` at the front hub E (= C when d = 0),
      inertia diag(I5, I6, I5) (``I6`` about the axle; the paper prints
      sigma(E) = diag(I5, I6, I6) but its Lagrangian uses I5 about both
      diameters: see ``docs/seed-errata.md``);
    * 4 front frame, mass ``m4`` at H, a distance ``h`` above C along the
      steering axis (the middle of the steering axis), inertia
      diag(I7, I7, I8) about front-frame axes, ``I8`` about the steering axis.

    (The paper's text calls body 3 the front frame and body 4 the front
    wheel, but its Lagrangian puts ``m3`` at C and ``m4 h`` on the steering
    axis; the reading above is the one its equations use.)

    Parameters
    ----------
    R, Rf : float
        Rear and front wheel radius [m].
    l : float
        Rear hub to steering axis along the rear frame [m].
    h : float
        Half the steering-axis length: front frame mass centre above C [m].
    d : float
        Fork offset [m].
    eps : float
        Caster angle [rad], ``|eps| < pi/2``.
    m1, m2, m3, m4 : float
        Masses [kg] of rear wheel, rear frame, front wheel, front frame.
    I1, I2, I3, I4, I5, I6, I7, I8 : float
        Moments of inertia [kg m^2] as listed above.
    g : float
        Gravitational acceleration [m/s^2].
    """

    R: float
    Rf: float
    l: float
    h: float
    d: float
    eps: float
    m1: float
    m2: float
    m3: float
    m4: float
    I1: float
    I2: float
    I3: float
    I4: float
    I5: float
    I6: float
    I7: float
    I8: float
    g: float = 9.81

    def __post_init__(self) -> None:
        """Validate every field; raise ValueError naming the first offender."""
        _check_finite(self)
        _check_positive(self, ("R", "Rf"), "a wheel radius")
        _check_positive(self, ("l",), "the length l")
        _check_positive(self, ("m1", "m2", "m3", "m4"), "a mass")
        if not abs(self.eps) < 0.5 * math.pi:
            msg = f"eps = {self.eps!r}: the caster angle must lie in (-pi/2, pi/2)"
            raise ValueError(msg)
        if not abs(self.R - self.Rf) < self.l:
            msg = f"l = {self.l!r}: must exceed |R - Rf| = {abs(self.R - self.Rf)!r}"
            raise ValueError(msg)
        if self.g < 0.0:
            msg = f"g = {self.g!r}: gravity must not be negative"
            raise ValueError(msg)
        _check_inertia("rear wheel", ("I1", "I2", "I1", ""), self.I1, self.I2, self.I1, 0.0)
        _check_inertia("rear frame", ("I3", "I4", "I4", ""), self.I3, self.I4, self.I4, 0.0)
        _check_inertia("front wheel", ("I5", "I6", "I5", ""), self.I5, self.I6, self.I5, 0.0)
        _check_inertia("front frame", ("I7", "I7", "I8", ""), self.I7, self.I7, self.I8, 0.0)

    @property
    def trail(self) -> float:
        """Trail ``Rf tan(eps) - d / cos(eps)`` [m] (the paper's section 2.2)."""
        return self.Rf * math.tan(self.eps) - self.d / math.cos(self.eps)

    @property
    def nominal_pitch(self) -> float:
        """Pitch of the rear-frame axis BC when upright and unsteered, ``asin((R - Rf)/l)``.

        The paper's pitch mu is measured from the horizontal; this project's
        pitch is measured from the nominal configuration, so
        ``mu_paper = pitch + nominal_pitch`` (zero when ``R == Rf``).
        """
        return math.asin((self.R - self.Rf) / self.l)

    @classmethod
    def paper_example(cls) -> FrosaliRicciParameters:
        """The paper's geometry (section 4) with assumed masses and inertias.

        Geometry from the paper: R = Rf = 0.35 m, l = 1.02 m, eps = 0.1 pi,
        d = 0.05 m (the paper prints 0.5 m; its figures and its 0.278 % claim
        need 0.05 m, see ``docs/seed-errata.md``).  ASSUMED (the paper gives
        none): h = 0.3 m; masses 2, 85, 3, 4 kg and inertias in the range of
        Meijaard's benchmark bicycle.
        """
        return cls(R=0.35, Rf=0.35, l=1.02, h=0.3, d=0.05, eps=0.1 * math.pi,
                   m1=2.0, m2=85.0, m3=3.0, m4=4.0,
                   I1=0.0603, I2=0.12, I3=9.2, I4=11.0, I5=0.1405, I6=0.28,
                   I7=0.06, I8=0.007)

    def to_benchmark(self) -> BenchmarkParameters:
        """Convert to Meijaard's parameters (see the class docstring for the reading).

        In the nominal configuration the rear hub is at height R, C at
        ``(l cos mu0, Rf)`` with ``mu0 = asin((R - Rf)/l)``, the front hub at
        ``(l cos mu0 + d / cos eps, Rf)``, so ``w = l cos mu0 + d / cos eps``,
        ``c = Rf tan eps - d / cos eps``, ``lam = eps``.  Rear frame mass centre
        at the midpoint of BC; front frame mass centre at ``C + h (-sin eps,
        cos eps)``.  The rear-frame tensor is rotated by mu0, the front-frame
        tensor by eps, into Meijaard's axes (whose xz products change sign
        with z pointing down).
        """
        mu0 = self.nominal_pitch
        ce, se = math.cos(self.eps), math.sin(self.eps)
        x_c = self.l * math.cos(mu0)
        # rear frame: diag(I3, I4, I4) about (BC, axle, normal); BC points
        # forward and down by mu0 (Z up): e1 = (cos mu0, -sin mu0).
        cm, sm_ = math.cos(mu0), math.sin(mu0)
        ixx_b = self.I3 * cm * cm + self.I4 * sm_ * sm_
        izz_b = self.I3 * sm_ * sm_ + self.I4 * cm * cm
        ixz_b_zup = -(self.I3 - self.I4) * cm * sm_
        # front frame: diag(I7, I7, I8) about (e1, axle, steering axis), with
        # e1 = (cos eps, sin eps) and the steering axis (-sin eps, cos eps), Z up.
        ixx_h = self.I7 * ce * ce + self.I8 * se * se
        izz_h = self.I7 * se * se + self.I8 * ce * ce
        ixz_h_zup = (self.I7 - self.I8) * ce * se
        return BenchmarkParameters(
            w=x_c + self.d / ce, c=self.trail, lam=self.eps, g=self.g,
            rR=self.R, mR=self.m1, IRxx=self.I1, IRyy=self.I2,
            xB=0.5 * x_c, zB=-0.5 * (self.R + self.Rf), mB=self.m2,
            IBxx=ixx_b, IByy=self.I4, IBzz=izz_b, IBxz=-ixz_b_zup,
            xH=x_c - self.h * se, zH=-(self.Rf + self.h * ce), mH=self.m4,
            IHxx=ixx_h, IHyy=self.I7, IHzz=izz_h, IHxz=-ixz_h_zup,
            rF=self.Rf, mF=self.m3, IFxx=self.I5, IFyy=self.I6,
        )
