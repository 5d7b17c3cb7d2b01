"""Monolithic closed loop of the nonlinear bicycle and the rider (a test reference, no FMI).

One ODE holds the bicycle's reduced state (``bicycle.model.REDUCED_NAMES``)
and the rider's internal state; the bicycle's inputs are the rider's
commands evaluated continuously, and the whole is integrated with scipy's
DOP853 at tight tolerance (:func:`simulate`).  :func:`simulate_zoh` is the
same loop with the values exchanged only every communication step h, held
constant in between (zero-order hold, as in co-simulation), with the
bicycle integrated over each step with the inputs held; it must converge to
:func:`simulate` at first order in h.

The lateral-force pulse is applied to the bicycle as an exact function of
time; both integrators restart at its edges.

Usage::

    python tests/support/closed_loop.py        # prints a summary of the acceptance cases
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

try:
    import rider  # noqa: F401
except ImportError:  # the package lives in fmu_src/ (bundled into the Rider FMU)
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "fmu_src"))

from rider import Measurements, Rider, RiderSettings

from bicycle import BenchmarkParameters
from bicycle.integrator import DormandPrince
from bicycle.linear import canonical_matrices
from bicycle.model import REDUCED_NAMES, initial_state, to_reduced, whipple

__all__ = ["Pulse", "Run", "fit_circle", "measure", "simulate", "simulate_zoh"]

N_BIKE = len(REDUCED_NAMES)
IX = {name: i for i, name in enumerate(REDUCED_NAMES)}


@dataclass(frozen=True)
class Pulse:
    """A lateral force [N] (positive pushes left) acting from ``start`` [s] for ``duration`` [s]."""

    force: float = 50.0
    start: float = 1.0
    duration: float = 0.1

    def __call__(self, t: float) -> float:
        """The force at time t (on during [start, start + duration))."""
        return self.force if self.start <= t < self.start + self.duration else 0.0

    def edges(self) -> tuple[float, float]:
        """Switch-on and switch-off times."""
        return self.start, self.start + self.duration


@dataclass
class Run:
    """Time histories of a closed-loop run (one row per output time)."""

    t: np.ndarray
    y: np.ndarray            # bicycle reduced state, REDUCED_NAMES order
    z: np.ndarray            # rider internal state
    speed: np.ndarray
    steer_torque: np.ndarray
    drive_torque: np.ndarray
    roll_reference: np.ndarray
    heading_reference: np.ndarray
    lateral_error: np.ndarray
    fallen_at: float | None = None
    info: dict = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        """History of one bicycle state (``REDUCED_NAMES``)."""
        return self.y[:, IX[name]]

    def at(self, name: str, t: float) -> float:
        """Value of a bicycle state at an output time (the nearest one)."""
        return float(self[name][int(np.argmin(np.abs(self.t - t)))])


def measure(wh, y) -> Measurements:  # noqa: ANN001
    """The rider's measurements from a bicycle reduced state."""
    roll, steer = y[IX["roll"]], y[IX["steer"]]
    pitch = wh.pitch(roll, steer)
    u_roll, u_steer, u_rear = y[IX["roll_rate"]], y[IX["steer_rate"]], y[IX["rear_wheel_rate"]]
    _, u_pitch, _ = wh.dependent_speeds(roll, pitch, steer, u_roll, u_steer, u_rear)
    return Measurements(x=float(y[IX["x"]]), y=float(y[IX["y"]]), yaw=float(y[IX["yaw"]]),
                        roll=float(roll), roll_rate=float(u_roll), steer=float(steer),
                        steer_rate=float(u_steer),
                        speed=float(wh.rear_contact_speed(u_rear, u_pitch)))


def _bike_rhs(wh, y, inputs) -> list[float]:  # noqa: ANN001
    """Bicycle reduced-state derivative with the inputs (steer, roll, drive torque, lateral force)."""
    yaw, roll, steer = y[2], y[3], y[4]
    pitch = wh.pitch(roll, steer)
    (u_roll, u_steer, u_rear, u_yaw, u_pitch, u_front), du = wh.accelerations(
        roll, pitch, steer, y[7], y[8], y[9], inputs)
    v = wh.rR * (u_rear + u_pitch)
    return [v * math.cos(yaw), v * math.sin(yaw), u_yaw, u_roll, u_steer, u_rear, u_front,
            du[0], du[1], du[2]]


def _setup(settings: RiderSettings | None, speed: float, params: BenchmarkParameters | None,
           roll: float = 0.0):
    params = params or BenchmarkParameters.benchmark()
    wh = whipple(params)
    s0 = initial_state(params, speed=speed, roll=roll)
    y0 = to_reduced(s0)
    rider_obj = None
    if settings is not None:
        rider_obj = Rider(settings, canonical_matrices(params), params.g, measure(wh, y0))
    return params, wh, y0, rider_obj


def _segments(t_end: float, pulse: Pulse | None) -> list[float]:
    cuts = [0.0]
    if pulse is not None:
        cuts += [e for e in pulse.edges() if 0.0 < e < t_end]
    return [*cuts, t_end]


def _record(wh, rider_obj, t, ys, zs):  # noqa: ANN001
    n = len(t)
    out = {k: np.zeros(n) for k in ("speed", "steer_torque", "drive_torque", "roll_reference",
                                    "heading_reference", "lateral_error")}
    for k in range(n):
        m = measure(wh, ys[k])
        out["speed"][k] = m.speed
        if rider_obj is not None:
            rider_obj.set_state_vector(zs[k])
            c = rider_obj.commands(t[k], m)
            out["steer_torque"][k] = c.steer_torque
            out["drive_torque"][k] = c.drive_torque
            out["roll_reference"][k] = c.roll_reference
            out["heading_reference"][k] = c.heading_reference
            out["lateral_error"][k] = c.lateral_error
    return out


def simulate(settings: RiderSettings | None, speed: float, t_end: float, *,
             pulse: Pulse | None = None, params: BenchmarkParameters | None = None,
             dt_output: float = 0.01, rtol: float = 1e-10, atol: float = 1e-10,
             roll_limit: float = 1.2, roll: float = 0.0, max_step: float = 0.02) -> Run:
    """Continuous closed loop from upright straight running at ``speed`` [m/s].

    ``settings`` None: no rider (all torques zero).  Integration stops when
    |roll| reaches ``roll_limit`` (``Run.fallen_at`` is then the time).
    ``max_step`` [s] bounds the integrator's step: while nothing happens
    (upright, straight, before the manoeuvre) the error estimate is zero and
    the step would otherwise grow until it jumps over the manoeuvre's start.
    """
    params, wh, y0, rider_obj = _setup(settings, speed, params, roll)
    nz = 1 if rider_obj is not None else 0
    state0 = [*y0, *(rider_obj.state_vector() if rider_obj else [])]
    force = pulse or (lambda _t: 0.0)

    lateral = [0.0]  # the force, constant within each integration segment

    def rhs(t: float, w: np.ndarray) -> list[float]:
        y = w[:N_BIKE]
        if rider_obj is None:
            return _bike_rhs(wh, y, (0.0, 0.0, 0.0, lateral[0]))
        m = measure(wh, y)
        rider_obj.set_state_vector(w[N_BIKE:])
        c = rider_obj.commands(t, m)
        dz = rider_obj.derivatives(t, m)
        return [*_bike_rhs(wh, y, (c.steer_torque, 0.0, c.drive_torque, lateral[0])), *dz]

    def fall(_t: float, w: np.ndarray) -> float:
        return roll_limit - abs(w[IX["roll"]])

    fall.terminal = True
    n_out = int(round(t_end / dt_output))
    grid = np.linspace(0.0, n_out * dt_output, n_out + 1)
    ts, ws = [], []
    cuts = _segments(t_end, pulse)
    w = np.array(state0, dtype=float)
    fallen_at = None
    nfev = 0
    for a, b in zip(cuts[:-1], cuts[1:]):
        # pulse edges lie on the output grid in every case used here; evaluate on the grid inside [a, b]
        inside = np.clip(grid[(grid >= a - 1e-12) & (grid <= b + 1e-12)], a, b)
        lateral[0] = force(0.5 * (a + b))
        sol = solve_ivp(rhs, (a, b), w, method="DOP853", t_eval=inside, rtol=rtol, atol=atol,
                        events=fall, max_step=max_step)
        nfev += sol.nfev
        if not sol.success:  # pragma: no cover
            raise RuntimeError(sol.message)
        keep = np.ones(sol.t.size, dtype=bool)
        if ts and sol.t.size and abs(sol.t[0] - ts[-1][-1]) < 1e-12:
            keep[0] = False
        ts.append(sol.t[keep])
        ws.append(sol.y.T[keep])
        if sol.status == 1:  # fallen: the last row is the state at the crossing
            fallen_at = float(sol.t_events[0][0])
            ts.append(sol.t_events[0][:1])
            ws.append(sol.y_events[0][:1])
            break
        if not (sol.t.size and abs(sol.t[-1] - b) < 1e-12):  # pragma: no cover
            msg = "output grid does not contain the segment end"
            raise RuntimeError(msg)
        w = sol.y[:, -1]
    t = np.concatenate(ts)
    wall = np.concatenate(ws)
    ys, zs = wall[:, :N_BIKE], wall[:, N_BIKE:N_BIKE + nz]
    rec = _record(wh, rider_obj, t, ys, zs)
    return Run(t=t, y=ys, z=zs, fallen_at=fallen_at, info={"nfev": nfev}, **rec)


def simulate_zoh(settings: RiderSettings, speed: float, t_end: float, h: float, *,
                 pulse: Pulse | None = None, params: BenchmarkParameters | None = None,
                 scheme: str = "jacobi", rtol: float = 1e-10, atol: float = 1e-10) -> Run:
    """Closed loop with values exchanged every ``h`` [s] and held constant in between.

    At each communication time t_k the rider reads the bicycle's outputs
    y_k and returns its commands u_k (direct feedthrough); the bicycle is
    integrated over [t_k, t_k + h] with u_k held (by the project's
    error-controlled Dormand-Prince 5(4), ``bicycle.integrator``, the
    integrator of the Bicycle FMU, restarted with the new inputs at every
    communication time).  The rider's internal state
    is advanced over the same step with ``Rider.advance`` and the
    measurements held at y_k (``scheme="jacobi"``) or at the bicycle's new
    outputs y_{k+1} (``scheme="gauss-seidel"``: bicycle first, then rider).
    Output rows are the communication times.
    """
    if scheme not in ("jacobi", "gauss-seidel"):
        msg = f"scheme = {scheme!r}: 'jacobi' or 'gauss-seidel'"
        raise ValueError(msg)
    params, wh, y0, rider_obj = _setup(settings, speed, params)
    force = pulse or (lambda _t: 0.0)
    n = int(round(t_end / h))
    if abs(n * h - t_end) > 1e-9 * t_end:
        msg = f"h = {h!r} does not divide t_end = {t_end!r}"
        raise ValueError(msg)
    edges = pulse.edges() if pulse is not None else ()
    y = np.array(y0, dtype=float)
    t_hist = np.zeros(n + 1)
    y_hist = np.zeros((n + 1, N_BIKE))
    z_hist = np.zeros((n + 1, 1))
    y_hist[0] = y
    z_hist[0] = rider_obj.state_vector()
    solver = None
    for k in range(n):
        t0, t1 = k * h, (k + 1) * h
        m = measure(wh, y)
        c = rider_obj.commands(t0, m)
        cuts = [t0, *(e for e in edges if t0 < e < t1), t1]
        for a, b in zip(cuts[:-1], cuts[1:]):
            inputs = (c.steer_torque, 0.0, c.drive_torque, force(0.5 * (a + b)))

            def fun(_t, w, inp=inputs):  # noqa: ANN001, ANN202
                return _bike_rhs(wh, w, inp)

            if solver is None:
                solver = DormandPrince(fun, a, y, rtol=rtol, atol=atol)
            else:  # new inputs: restart the FSAL derivative, keep the step size
                solver.fun = fun
                solver.f = fun(solver.t, solver.y)
            solver.advance_to(b)
            y = np.array(solver.y)
        m_next = measure(wh, y)
        rider_obj.advance(t0, h, m if scheme == "jacobi" else m_next)
        t_hist[k + 1] = t1
        y_hist[k + 1] = y
        z_hist[k + 1] = rider_obj.state_vector()
    rec = _record(wh, rider_obj, t_hist, y_hist, z_hist)
    return Run(t=t_hist, y=y_hist, z=z_hist, **rec)


def fit_circle(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """Least-squares circle through points (Kasa's algebraic fit): centre x, centre y, radius."""
    a = np.column_stack([2.0 * x, 2.0 * y, np.ones_like(x)])
    b = x * x + y * y
    (cx, cy, c), *_ = np.linalg.lstsq(a, b, rcond=None)
    return float(cx), float(cy), float(math.sqrt(c + cx * cx + cy * cy))


def _summary(**kw: float) -> None:  # pragma: no cover - a report for humans
    for v in (2.0, 3.0, 5.0, 8.0):
        for ctl in (1, 0):
            run = simulate(RiderSettings(controller=ctl, target_speed=v, **kw), v, 10.0, pulse=Pulse())
            print(f"push v={v} ctl={ctl}: peak roll {np.abs(run['roll']).max():.4f} "
                  f"final yaw {run['yaw'][-1]:+.5f} final y {run['y'][-1]:+.4f} "
                  f"peak torque {np.abs(run.steer_torque).max():.2f}")
    run = simulate(RiderSettings(maneuver=1, **kw), 5.0, 10.0)
    print(f"lane change: y(8) {run.at('y', 8.0):.4f} yaw(8) {run.at('yaw', 8.0):+.5f} "
          f"peak roll {np.abs(run['roll']).max():.4f} peak torque {np.abs(run.steer_torque).max():.2f}")
    run = simulate(RiderSettings(maneuver=2, target_speed=4.0, turn_radius=10.0, **kw), 4.0, 20.0)
    late = run.t >= 12.0
    _, _, r = fit_circle(run["x"][late], run["y"][late])
    print(f"turn: fitted radius {r:.4f}")
    run = simulate(RiderSettings(maneuver=3, **kw), 5.0, 15.0)
    print(f"slalom: peak roll {np.abs(run['roll']).max():.4f} "
          f"peak |lateral error| {np.abs(run.lateral_error).max():.4f}")


if __name__ == "__main__":  # pragma: no cover
    _summary(**{k: float(v) for k, v in (a.split("=") for a in sys.argv[1:])})
