"""Linear-quadratic regulator for the balance loop: Riccati equation and gain schedule.

Only numpy and the standard library: this module runs inside the Rider FMU.

The continuous-time algebraic Riccati equation (CARE)

    A^T P + P A - P B R^-1 B^T P + Q = 0

is solved from the stable invariant subspace of the Hamiltonian matrix

    H = [[A, -B R^-1 B^T], [-Q, -A^T]]

(MacFarlane 1963; Potter 1966; Laub 1979): if the columns of [U1; U2] span
the invariant subspace of H belonging to its n eigenvalues with negative real
part, the stabilizing solution is P = U2 U1^-1.  The eigenvector basis is
then polished by Newton-Kleinman iterations (Kleinman 1968), each a Lyapunov
equation solved through its Kronecker form (n = 4 here, so a 16 x 16 linear
system), which brings the residual to rounding level.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence

import numpy as np

from .schedule import NoStabilizingGainError, NoSteadyTurnError, coupling_problem, grid_problem

__all__ = [
    "GainSchedule",
    "care",
    "care_residual",
    "lqr",
    "lyapunov",
    "state_space",
    "steady_turn",
]


def state_space(canonical: Sequence[np.ndarray], g: float, v: float) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of the linearized bicycle at speed ``v`` with the steer torque as the only input.

    State x = (roll, steer, roll rate, steer rate), input u = steer torque,
    from M q'' + v C1 q' + (g K0 + v^2 K2) q = (0, u).
    """
    mass, c1, k0, k2 = (np.asarray(m, dtype=float) for m in canonical)
    minv = np.linalg.inv(mass)
    a = np.zeros((4, 4))
    a[0:2, 2:4] = np.eye(2)
    a[2:4, 0:2] = -minv @ (g * k0 + v * v * k2)
    a[2:4, 2:4] = -minv @ (v * c1)
    b = np.zeros((4, 1))
    b[2:4, 0] = minv[:, 1]
    return a, b


def steady_turn(canonical: Sequence[np.ndarray], g: float, v: float) -> tuple[float, float]:
    """Steer angle and steer torque per unit roll that hold a steady turn at speed ``v``.

    With q = (roll, steer) constant, (g K0 + v^2 K2) q = (0, T): the first
    row (no roll torque) gives steer = -K[0,0]/K[0,1] roll, the second the
    torque.  Returns (steer / roll [1], torque / roll [N m/rad]).

    Raises
    ------
    ValueError
        If K[0,1] vanishes at this speed (the steer does not act on the roll
        equation statically: no steady turn of the linear model).
    """
    _, _, k0, k2 = (np.asarray(m, dtype=float) for m in canonical)
    k = g * k0 + v * v * k2
    if abs(k[0, 1]) < 1e-12 * max(1.0, abs(k[0, 0])):
        msg = f"v = {v!r}: the linear model has no steady turn at this speed"
        raise ValueError(msg)
    steer_per_roll = -k[0, 0] / k[0, 1]
    torque_per_roll = k[1, 0] + k[1, 1] * steer_per_roll
    return float(steer_per_roll), float(torque_per_roll)


def lyapunov(a: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The solution X of A^T X + X A + Q = 0 (Kronecker form; A must have no eigenvalue pair summing to 0)."""
    n = a.shape[0]
    eye = np.eye(n)
    # row-major vec: vec(A^T X) = (A^T kron I) vec(X), vec(X A) = (I kron A^T) vec(X)
    op = np.kron(a.T, eye) + np.kron(eye, a.T)
    x = np.linalg.solve(op, -q.reshape(-1)).reshape(n, n)
    return 0.5 * (x + x.T)


def care_residual(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray, p: np.ndarray) -> np.ndarray:
    """A^T P + P A - P B R^-1 B^T P + Q."""
    return a.T @ p + p @ a - p @ b @ np.linalg.solve(r, b.T @ p) + q


def care(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray, newton_steps: int = 3) -> np.ndarray:
    """Stabilizing solution P of the continuous-time algebraic Riccati equation.

    Parameters
    ----------
    a, b : ndarray, shapes (n, n) and (n, m)
        The plant x' = A x + B u.
    q, r : ndarray, shapes (n, n) and (m, m)
        State weight (symmetric, positive semi-definite) and input weight
        (symmetric, positive definite) of the cost integral of x^T Q x + u^T R u.
    newton_steps : int
        Newton-Kleinman refinements after the Hamiltonian solution.

    Raises
    ------
    ValueError
        If the Hamiltonian has eigenvalues on the imaginary axis (no
        stabilizing solution: (A, B) not stabilizable or (Q, A) with an
        unobservable mode on the axis) or the subspace basis is singular.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    q = np.asarray(q, dtype=float)
    r = np.asarray(r, dtype=float)
    n = a.shape[0]
    s = b @ np.linalg.solve(r, b.T)
    ham = np.block([[a, -s], [-q, -a.T]])
    w, vec = np.linalg.eig(ham)
    scale = max(1.0, float(np.max(np.abs(w))))
    if np.min(np.abs(w.real)) < 1e-10 * scale:
        msg = "the Hamiltonian has eigenvalues on the imaginary axis: no stabilizing solution"
        raise ValueError(msg)
    stable = vec[:, w.real < 0.0]
    if stable.shape[1] != n:  # pragma: no cover - Hamiltonian spectra are symmetric
        msg = "the Hamiltonian's stable subspace has the wrong dimension"
        raise ValueError(msg)
    u1, u2 = stable[:n, :], stable[n:, :]
    if np.linalg.cond(u1) > 1e12:
        msg = "the stable subspace of the Hamiltonian has a singular basis: no stabilizing solution"
        raise ValueError(msg)
    p = np.linalg.solve(u1.T, u2.T).T.real  # U2 U1^-1
    p = 0.5 * (p + p.T)
    for _ in range(newton_steps):
        k = np.linalg.solve(r, b.T @ p)
        ak = a - b @ k
        if np.max(np.linalg.eigvals(ak).real) >= 0.0:  # pragma: no cover - P is stabilizing
            break
        p = lyapunov(ak, q + k.T @ r @ k)
    return p


def lqr(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """The optimal state feedback gain K (u = -K x) of the infinite-horizon LQ problem."""
    p = care(a, b, q, r)
    return np.linalg.solve(np.asarray(r, dtype=float), np.asarray(b, dtype=float).T @ p)


class GainSchedule:
    """Balance gains, steady-turn ratios and feedforward precomputed on a speed grid.

    For each grid speed v: the LQR gain K(v) (u = -K x, x = (roll, steer,
    roll rate, steer rate)) of the linearized bicycle with weights Q = diag
    ``weights`` and R = ``r``, and the steady-turn ratios of
    :func:`steady_turn`.  Between grid speeds every quantity is interpolated
    linearly; outside the grid it is held at the end values.

    Parameters
    ----------
    canonical : (M, C1, K0, K2)
        The linearized bicycle.
    g : float
        Gravitational acceleration [m/s^2].
    speeds : sequence of float
        Increasing grid speeds [m/s].
    gains : callable or None
        ``gains(v) -> K`` (shape (4,)) instead of the LQR (the hand-tuned law).
    weights, r : as for :func:`lqr`
        Used when ``gains`` is None.
    """

    def __init__(self, canonical: Sequence[np.ndarray], g: float, speeds: Sequence[float], *,
                 weights: Sequence[float] = (1.0, 1.0, 1.0, 1.0), r: float = 1.0,
                 gains=None) -> None:  # noqa: ANN001
        problem = grid_problem([float(v) for v in speeds])
        if problem:
            raise ValueError(problem)
        self.speeds = np.array([float(v) for v in speeds])
        problem = coupling_problem(canonical, g, [float(v) for v in self.speeds])
        if problem:
            raise NoSteadyTurnError(problem)
        q = np.diag([float(x) for x in weights])
        rr = np.array([[float(r)]])
        k_rows, ff_rows = [], []
        for v in self.speeds:
            a, b = state_space(canonical, g, float(v))
            try:
                k = np.asarray(gains(float(v)), dtype=float).reshape(4) if gains is not None \
                    else lqr(a, b, q, rr).reshape(4)
            except ValueError as err:
                msg = f"v = {float(v)!r}: {err}"
                raise NoStabilizingGainError(msg) from err
            try:
                steer_per_roll, torque_per_roll = steady_turn(canonical, g, float(v))
            except ValueError as err:
                raise NoSteadyTurnError(str(err)) from err
            k_rows.append(k)
            ff_rows.append((steer_per_roll, torque_per_roll))
        self.gains = np.array(k_rows)
        self.feedforward = np.array(ff_rows)
        # the table as plain floats: a lookup per step costs no numpy call
        self._grid = [float(v) for v in self.speeds]
        self._gain_rows = [tuple(float(x) for x in row) for row in self.gains]
        self._ff_rows = [tuple(float(x) for x in row) for row in self.feedforward]
        self._last: tuple[float, int, float] | None = None

    def _weights(self, v: float) -> tuple[int, float]:
        if self._last is not None and self._last[0] == v:
            return self._last[1], self._last[2]
        grid = self._grid
        if not math.isfinite(v) or v <= grid[0]:
            i, f = 0, 0.0
        elif v >= grid[-1]:
            i, f = len(grid) - 2, 1.0
        else:
            i = bisect.bisect_right(grid, v) - 1
            f = (v - grid[i]) / (grid[i + 1] - grid[i])
        self._last = (v, i, f)
        return i, f

    def gain(self, v: float) -> tuple[float, float, float, float]:
        """K(v): the gains of (roll, steer, roll rate, steer rate), linearly interpolated in speed."""
        i, f = self._weights(v)
        a, b, g = self._gain_rows[i], self._gain_rows[i + 1], 1.0 - f
        return (g * a[0] + f * b[0], g * a[1] + f * b[1], g * a[2] + f * b[2], g * a[3] + f * b[3])

    def steady(self, v: float) -> tuple[float, float]:
        """(steer / roll, steer torque / roll) of the steady turn at speed v."""
        i, f = self._weights(v)
        a, b, g = self._ff_rows[i], self._ff_rows[i + 1], 1.0 - f
        return g * a[0] + f * b[0], g * a[1] + f * b[1]
