"""Dormand-Prince 5(4) integrator with error control, exact step ends and event location.

Pure Python (no scipy), because it runs inside the FMU.  Its complete state
is ``(t, y, f, h)`` (time, state, derivative at (t, y), next step size): with
the same state and the same right-hand side it reproduces its results bit for
bit, which is what FMI's get/set FMU state needs.

Coefficients: J. R. Dormand and P. J. Prince, "A family of embedded
Runge-Kutta formulae", J. Comput. Appl. Math. 6 (1980) 19-26 (the RK5(4)7M
pair, first same as last).  Step-size control and initial step: E. Hairer,
S. P. Norsett, G. Wanner, Solving Ordinary Differential Equations I, 2nd ed.,
section II.4.
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Callable, Iterable, Sequence

from . import native
from .eom import PitchError

__all__ = ["DormandPrince", "IntegrationError", "NativeDormandPrince"]

Rhs = Callable[[float, Sequence[float]], list[float]]

# Butcher tableau (rows of a), nodes c, 5th-order weights b, error weights e = b - b*.
_C = (0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0)
_A = (
    (),
    (1 / 5,),
    (3 / 40, 9 / 40),
    (44 / 45, -56 / 15, 32 / 9),
    (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
    (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
    (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84),
)
_E = (71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40)

_SAFETY = 0.9
_FAC_MIN = 0.2
_FAC_MAX = 5.0
_EVENT_TOL = 1e-9  # s
# The work of one call of advance_to is bounded: at most _BASE_STEPS + _STEPS_PER_SECOND * (t_end - t)
# steps (a smooth ride takes one to a few per 10 ms); beyond, the problem is singular or far too stiff.
# And never more than _MAX_STEPS, whatever the interval (0.2 s of work in the kernel; about 100 s of a
# smooth ride): a longer interval must be integrated in several calls.
_BASE_STEPS = 500.0
_STEPS_PER_SECOND = 20000.0
_MAX_STEPS = 20000.0


def step_budget(interval: float) -> float:
    """The most steps one ``advance_to`` over ``interval`` seconds may take."""
    return min(_BASE_STEPS + _STEPS_PER_SECOND * interval, _MAX_STEPS)


def budget_message(limit: float, t_start: float, t_end: float, t_failed: float) -> str:
    """Why an ``advance_to`` from ``t_start`` to ``t_end`` stopped at ``t_failed`` after ``limit`` steps."""
    if limit >= _MAX_STEPS:
        return (f"more than {limit:.0f} steps between t = {t_start!r} and {t_failed!r}, which is as many as "
                f"one call may take: the interval to t = {t_end!r} is too long for one step (a smooth ride "
                "takes about 200 steps a second; take shorter steps)")
    return (f"more than {limit:.0f} steps between t = {t_start!r} and {t_failed!r}: "
            "the equations are singular or far too stiff here")


def _check_tolerances(rtol: float, atol: float) -> None:
    for name, value in (("rtol", rtol), ("atol", atol)):
        if not (value > 0.0 and math.isfinite(value)):
            msg = f"{name} = {value!r}: must be positive and finite"
            raise ValueError(msg)


class IntegrationError(ArithmeticError):
    """The integrator cannot continue (step size underflow or non-finite derivatives)."""


class DormandPrince:
    """Explicit Runge-Kutta 5(4) with error control.

    Parameters
    ----------
    fun : callable
        ``fun(t, y) -> list`` of derivatives.
    t0 : float
        Initial time.
    y0 : sequence of float
        Initial state.
    rtol, atol : float
        Relative and absolute tolerances of the local error.
    h0 : float, optional
        First step size; None picks one (Hairer et al., II.4).
    """

    def __init__(self, fun: Rhs, t0: float, y0: Sequence[float], *, rtol: float = 1e-8,
                 atol: float = 1e-10, h0: float | None = None) -> None:
        _check_tolerances(rtol, atol)
        self.fun = fun
        self.rtol = rtol
        self.atol = atol
        self.t = float(t0)
        self.y = [float(v) for v in y0]
        self.f = fun(self.t, self.y)
        self._check(self.f, self.t)
        self.h = h0 if h0 is not None else self._initial_step()
        self.n_steps = 0
        self.n_rejected = 0

    # -- state for FMI get/set -------------------------------------------------
    def get_state(self) -> tuple:
        """Everything that determines the future: (t, y, f, h, counters)."""
        return (self.t, tuple(self.y), tuple(self.f), self.h, self.n_steps, self.n_rejected)

    def set_state(self, state: tuple) -> None:
        """Restore a state returned by :meth:`get_state`."""
        t, y, f, h, n_steps, n_rejected = state
        self.t, self.y, self.f, self.h = float(t), list(y), list(f), float(h)
        self.n_steps, self.n_rejected = int(n_steps), int(n_rejected)

    # -- internals ----------------------------------------------------------------
    @staticmethod
    def _check(f: Sequence[float], t: float) -> None:
        if not all(math.isfinite(v) for v in f):
            msg = f"non-finite derivative at t = {t!r}"
            raise IntegrationError(msg)

    def _norm(self, e: Sequence[float], y0: Sequence[float], y1: Sequence[float]) -> float:
        atol, rtol = self.atol, self.rtol
        s = self._sum_of_squares(ei / (atol + rtol * max(abs(a), abs(b))) for ei, a, b in zip(e, y0, y1))
        return math.sqrt(s / len(e))

    @staticmethod
    def _sum_of_squares(values: Iterable[float]) -> float:
        """Sum of squares, left to right from 0.0: products and plain additions, as the native kernel sums.

        Not ``** 2`` (libm's pow, not always equal to x * x) and not ``sum`` (compensated from Python 3.12).
        """
        s = 0.0
        for v in values:
            s += v * v
        return s

    def _initial_step(self) -> float:
        y0, f0 = self.y, self.f
        sq = self._sum_of_squares
        d0 = math.sqrt(sq(v / (self.atol + self.rtol * abs(v)) for v in y0) / len(y0))
        d1 = math.sqrt(sq(fv / (self.atol + self.rtol * abs(v)) for fv, v in zip(f0, y0)) / len(y0))
        h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
        y1 = [v + h0 * fv for v, fv in zip(y0, f0)]
        f1 = self.fun(self.t + h0, y1)
        d2 = math.sqrt(sq((a - b) / (self.atol + self.rtol * abs(v))
                          for a, b, v in zip(f1, f0, y0)) / len(y0)) / h0
        dmax = max(d1, d2)
        h1 = max(1e-6, h0 * 1e-3) if dmax <= 1e-15 else (0.01 / dmax) ** 0.2
        return min(100.0 * h0, h1)

    def _stages(self, t: float, y: Sequence[float], f: Sequence[float],
                h: float) -> tuple[list[float], list[float], list[list[float]]]:
        """One Dormand-Prince step: (y_new, f_new, stage derivatives)."""
        fun = self.fun
        k = [list(f)]
        n = len(y)
        for i in range(1, 7):
            a = _A[i]
            yi = list(y)
            for j, aij in enumerate(a):
                if aij != 0.0:
                    kj = k[j]
                    ha = h * aij
                    for m in range(n):
                        yi[m] += ha * kj[m]
            k.append(fun(t + _C[i] * h, yi))
        # stage 7 is evaluated at the 5th-order solution (FSAL): yi is y_new
        return yi, k[6], k

    def _error(self, h: float, k: list[list[float]]) -> list[float]:
        n = len(k[0])
        e = [0.0] * n
        for j, ej in enumerate(_E):
            if ej != 0.0:
                kj = k[j]
                for m in range(n):
                    e[m] += h * ej * kj[m]
        return e

    def single_step(self, h: float) -> tuple[list[float], list[float]]:
        """One step of size ``h`` from the current state without error control (event location)."""
        y_new, f_new, _ = self._stages(self.t, self.y, self.f, h)
        return y_new, f_new

    def step(self, t_limit: float) -> bool:
        """Take one accepted step, not beyond ``t_limit``; True if it landed on ``t_limit``."""
        t, y, f = self.t, self.y, self.f
        h_proposal = self.h
        while True:
            remaining = t_limit - t
            clipped = h_proposal >= remaining * (1.0 - 1e-12)
            h = remaining if clipped else h_proposal
            if h <= 1e-14 * max(1.0, abs(t)):
                msg = f"step size {h!r} too small at t = {t!r}"
                raise IntegrationError(msg)
            try:
                y_new, f_new, k = self._stages(t, y, f, h)
            except ArithmeticError:  # a stage left the configurations (no pitch, singular): smaller
                h_proposal = h * _FAC_MIN
                self.n_rejected += 1
                continue
            err = self._norm(self._error(h, k), y, y_new)
            if not math.isfinite(err) or not all(math.isfinite(v) for v in f_new):
                h_proposal = h * _FAC_MIN
                self.n_rejected += 1
                continue
            if err <= 1.0:
                fac = _FAC_MAX if err == 0.0 else min(_FAC_MAX, max(_FAC_MIN, _SAFETY * err ** -0.2))
                h_next = h * fac
                if clipped:
                    h_next = max(h_next, h_proposal)
                self.t = t_limit if clipped else t + h
                self.y, self.f, self.h = y_new, f_new, h_next
                self.n_steps += 1
                return clipped
            self.n_rejected += 1
            h_proposal = h * min(1.0, max(_FAC_MIN, _SAFETY * err ** -0.2))

    def advance_to(self, t_end: float,
                   event: Callable[[float, Sequence[float]], float] | None = None) -> bool:
        """Integrate to exactly ``t_end``; stop early where ``event(t, y)`` changes sign.

        Returns
        -------
        bool
            True if an event stopped the integration (the state is then at
            the event, located to about 1e-9 s), False if ``t_end`` was reached.
        """
        if t_end < self.t:
            msg = f"t_end = {t_end!r} is before the current time {self.t!r}"
            raise ValueError(msg)
        g0 = event(self.t, self.y) if event is not None else 0.0
        t_start, taken, limit = self.t, 0, step_budget(t_end - self.t)
        while self.t < t_end:
            taken += 1
            if taken > limit:
                raise IntegrationError(budget_message(limit, t_start, t_end, self.t))
            saved = self.get_state()
            self.step(t_end)
            if event is None:
                continue
            g1 = event(self.t, self.y)
            if g0 * g1 < 0.0 or (g1 == 0.0 and g0 != 0.0):
                self._locate(saved, event, g0, g1)
                return True
            g0 = g1
        return False

    def _locate(self, saved: tuple, event: Callable[[float, Sequence[float]], float],
                g0: float, g1: float) -> None:
        """Find the sign change of ``event`` inside the last step (Illinois method).

        Every trial point is one Runge-Kutta step from the start of the last
        step, so the located state is the integrator's own solution.  The
        state is left at the first trial point past the crossing.
        """
        t_end, y_end, f_end, h_next = self.t, self.y, self.f, self.h
        self.set_state(saved)
        t0 = self.t
        a, b, fa, fb = 0.0, t_end - t0, g0, g1
        after = (b, y_end, f_end)
        side = 0
        for _ in range(200):
            if b - a <= _EVENT_TOL:
                break
            c = (a * fb - b * fa) / (fb - fa)
            if not a < c < b:
                c = 0.5 * (a + b)
            try:
                y_c, f_c = self.single_step(c)
            except ArithmeticError:  # no state there: beyond the crossing
                b = c
                continue
            fc = event(t0 + c, y_c)
            if fc == 0.0 or fc * fb > 0.0:  # c is past the crossing
                b, fb = c, fc
                after = (c, y_c, f_c)
                if fc == 0.0:
                    break
                if side == -1:
                    fa *= 0.5
                side = -1
            else:
                a, fa = c, fc
                if side == 1:
                    fb *= 0.5
                side = 1
        h, y_h, f_h = after
        self.t, self.y, self.f, self.h = t0 + h, y_h, f_h, h_next
        self.n_steps += 1


class NativeDormandPrince:
    """:class:`DormandPrince` on the bicycle's reduced equations, in the native kernel.

    The same algorithm operation for operation (``native/kernel.c``), with
    the right-hand side of ``model.reduced_rhs`` and, if ``roll_limit`` > 0,
    the fall events of ``simulator.Simulator`` built in: one
    :meth:`advance_to` is one call into native code.  Its state has the
    format of :meth:`DormandPrince.get_state`, so a state of either restores
    in the other.

    Parameters
    ----------
    params : sequence of 26 floats
        Meijaard's parameters, ``BenchmarkParameters.as_tuple()``.
    t0, y0, rtol, atol
        As for :class:`DormandPrince`.
    inputs : sequence of 4 floats
        Steer torque, roll torque, drive torque, lateral force, held constant.
    roll_limit : float
        |roll| of the fall event; 0: no events.
    """

    def __init__(self, params: Sequence[float], t0: float, y0: Sequence[float], *, rtol: float,
                 atol: float, inputs: Sequence[float] = (0.0, 0.0, 0.0, 0.0),
                 roll_limit: float = 0.0) -> None:
        _check_tolerances(rtol, atol)
        self._lib = native.library()
        self.s = native.Solver()
        self._ref = ctypes.byref(self.s)
        self._inputs = (ctypes.c_double * native.N_INPUTS)()
        self._out = (ctypes.c_double * native.N_OUTPUTS)()
        self._step = native.raw_library().bk_step  # the hot path: ctypes objects only
        self._t_end = float(t0)
        self._raise(self._lib.bk_solver_init(
            self._ref, native.doubles(params, native.N_PARAMETERS), float(t0),
            native.doubles(y0, native.N), rtol, atol, roll_limit,
            native.doubles(inputs, native.N_INPUTS)), float(t0))

    def _raise(self, status: int, t: float) -> None:
        if status in (native.OK, native.EVENT):
            return
        y = self.s.y
        if status == native.PITCH:
            msg = f"no pitch puts the front wheel on the ground near roll = {y[3]!r}, steer = {y[4]!r}"
            raise PitchError(msg)
        if status == native.SINGULAR:
            msg = "singular 3 x 3 matrix"
            raise ZeroDivisionError(msg)
        if status == native.TOO_MANY:
            limit = step_budget(self._t_end - t)
            raise IntegrationError(budget_message(limit, t, self._t_end, self.s.fail_t))
        if status == native.STEP:
            msg = f"step size too small at t = {self.s.fail_t!r}"
            raise IntegrationError(msg)
        msg = f"non-finite derivative at t = {t!r}"
        raise IntegrationError(msg)

    # -- the interface of DormandPrince ------------------------------------------------
    @property
    def t(self) -> float:
        """Current time."""
        return self.s.t

    @property
    def y(self) -> list[float]:
        """Current state."""
        return self.s.y[:]

    @property
    def f(self) -> list[float]:
        """Derivative at the current state."""
        return self.s.f[:]

    @property
    def h(self) -> float:
        """Next step size."""
        return self.s.h

    @property
    def n_rhs(self) -> int:
        """Right-hand-side evaluations so far."""
        return self.s.model.n_rhs

    def get_state(self) -> tuple:
        """Everything that determines the future: (t, y, f, h, counters)."""
        s = self.s
        return (s.t, tuple(s.y), tuple(s.f), s.h, s.n_steps, s.n_rejected)

    def set_state(self, state: tuple, inputs: Sequence[float] | None = None) -> None:
        """Restore a state returned by :meth:`get_state` (of either integrator), and the inputs it had."""
        t, y, f, h, n_steps, n_rejected = state
        s = self.s
        if inputs is not None:
            s.model.inputs[:] = [float(v) for v in inputs]
        s.t, s.h = float(t), float(h)
        s.y[:] = [float(v) for v in y]
        s.f[:] = [float(v) for v in f]
        s.n_steps, s.n_rejected = int(n_steps), int(n_rejected)

    def _check_end(self, t_end: float) -> None:
        if t_end < self.s.t:
            msg = f"t_end = {t_end!r} is before the current time {self.s.t!r}"
            raise ValueError(msg)

    def advance_to(self, t_end: float) -> bool:
        """Integrate to exactly ``t_end``; True if the fall event stopped it (see the class)."""
        self._check_end(t_end)
        t, self._t_end = self.s.t, t_end
        status = self._lib.bk_advance(self._ref, float(t_end))
        self._raise(status, t)
        return status == native.EVENT

    def step(self, t_end: float, inputs: Sequence[float]) -> tuple[bool, list[float]]:
        """Hold ``inputs``, :meth:`advance_to` ``t_end``, and give the :meth:`outputs`: one native call.

        On an error (raised as :meth:`advance_to` raises it) nothing has changed.
        """
        self._check_end(t_end)
        t, self._t_end = self.s.t, t_end
        self._inputs[:] = inputs
        status = self._step(self._ref, ctypes.c_double(t_end), self._inputs, self._out)
        self._raise(status, t)
        return status == native.EVENT, self._out[:]

    def entry(self) -> tuple[int, int, int]:
        """For a native caller: the address of ``bk_step``, of this solver's ``bk_solver``, and its size.

        ``bk_step(solver, t_end, inputs, outputs)`` is :meth:`step` in one C
        call (0: the step completed; else an event or an error, and on an
        error nothing changed).  After such calls :meth:`inputs` tells the
        inputs the solver holds.
        """
        function = ctypes.cast(self._step, ctypes.c_void_p).value
        return int(function or 0), ctypes.addressof(self.s), ctypes.sizeof(self.s)

    def equations_entry(self) -> tuple[int, int]:
        """For an integrator in native code: the addresses of ``bk_equations`` and of this ``bk_solver``.

        ``bk_equations(solver, inputs, y, dy, z, out)`` (``native/kernel.h``)
        gives the derivatives, the fall events one by one and the outputs at
        any state ``y`` of this bicycle, without advancing the solver.
        """
        function = ctypes.cast(native.raw_library().bk_equations, ctypes.c_void_p).value
        return int(function or 0), ctypes.addressof(self.s)

    def inputs(self) -> tuple[float, ...]:
        """The inputs the solver holds."""
        return tuple(self.s.model.inputs)

    def outputs(self) -> list[float]:
        """``simulator.OUTPUT_NAMES`` but ``fallen``, at the current state."""
        status = self._lib.bk_outputs(ctypes.byref(self.s.model), self.s.y, self._out)
        self._raise(status, self.s.t)
        return self._out[:]
