"""The co-simulation master: fixed communication step, Gauss-Seidel or Jacobi.

It talks to the FMUs only through FMI (:mod:`cosim.fmi.fmu`).  One run:

1. instantiate every component, ``fmi2SetupExperiment``, enter
   initialization, set parameters (the system's bindings, then the
   scenario's overrides);
2. leave initialization component by component, in feedthrough order
   (components whose outputs do not depend on their inputs first), passing
   each one's outputs to the inputs of those still initializing, and finally
   over every connection, so that all inputs are consistent before the first
   step;
3. step from ``start_time`` to ``stop_time`` at ``t_k = start + k h``
   (computed, not accumulated; where the stop time is no multiple of the
   step, a last, shorter step ends the run exactly at it):

   * **Gauss-Seidel** (default): components in feedthrough order; each takes
     the newest outputs of its sources, steps, and publishes its outputs;
   * **Jacobi**: every input takes the outputs of the previous communication
     point, then all components step;

   time-table disturbances set their (unconnected) inputs at each ``t_k``;
   the steps are made by the C loop of :mod:`cosim.engine.native` where it is
   built (the same calls in the same order: the same rows, bit for bit),
   which returns to Python before a disturbance switches, after each 50 ms
   slice, at a Discard and at a failed call; else, and for disturbances on
   inputs that are not Reals, by the Python loop (:func:`_step`), the
   reference;
4. a step that returns Discard with terminated = true (the bicycle fell)
   ends the run cleanly: the outputs at that moment (fmi2LastSuccessfulTime,
   the fall's time) are recorded, the other components' as they were at the
   step's start; a component that reached no time beyond it adds no row (the
   times of the rows always increase); any other failed FMI call
   raises :class:`~cosim.errors.FmuCallError` with the results so far
   attached;
5. a ``stop`` request (an interrupt) ends the run at the next
   communication point the loop asks at (each return of the C loop), or
   before it between the FMI calls that
   instantiate and initialize the FMUs, with status ``interrupted`` (an FMI
   call in progress is never interrupted: an FMU's own Python code may be
   running in it); the FMUs are terminated and freed in every case.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from cosim.errors import CosimError, FmuCallError
from cosim.fmi.fmu import Exchange, Slave
from cosim.fmi.pool import Pool

from . import native
from .clock import Clock, communication_points
from .columns import column_info
from .plan import Plan
from .result import RunResult
from .scenario import Disturbance

__all__ = ["simulate"]


def _feedthrough_order(slaves: dict[str, Slave]) -> list[str]:
    """Components without direct feedthrough first (stable in the system's order).

    An output feeds through where it depends on an input (a dependency on a continuous state does
    not: the Bicycle's outputs are its states' functions); one that declares no dependencies is
    taken as not feeding through, as the master always has.
    """
    def feeds_through(slave: Slave) -> bool:
        return any(d.causality == "input" for u in slave.model.outputs for d in u.dependencies or ())
    return sorted(slaves, key=lambda n: feeds_through(slaves[n]))


class _Interrupted(Exception):  # noqa: N818 - not an error: the run ends there
    """A stop request answered between the FMI calls of instantiation or initialization."""


class _Run:
    """State of one run: the slaves, what each exchanges every step, their latest outputs."""

    def __init__(self, plan: Plan, work_dir: Path | None = None,
                 stop: Callable[[], str | None] | None = None, pool: Pool | None = None,
                 fmi_log: Callable[[str], None] | None = None) -> None:
        self.plan = plan
        self.fmi_log = fmi_log
        self.work_dir = work_dir
        self.stop = stop
        self.pool = pool
        self.slaves: dict[str, Slave] = {}
        self.outputs: dict[str, list[str]] = {}
        self.exchanges: dict[str, Exchange] = {}
        self.values: dict[str, list[Any]] = {}  # latest outputs, in the order of self.outputs
        self.sources: dict[str, list[tuple[str, int]]] = {}  # per connected input: (source, output index)
        # per component: the disturbances on Real inputs that are not connected, written with the
        # connected inputs (after them), and the others, set on their own after those
        self.driven: dict[str, list[Disturbance]] = {}
        self.set_apart: dict[str, list[Disturbance]] = {}

    def checkpoint(self, doing: str) -> None:
        """Between two FMI calls: end the run here if a stop was asked for (raises :class:`_Interrupted`)."""
        reason = self.stop() if self.stop is not None else None
        if reason:
            msg = f"interrupted by {reason} while {doing}"
            raise _Interrupted(msg)

    def open(self) -> None:
        for name, path in self.plan.fmus.items():
            self.checkpoint("instantiating the FMUs")
            if self.pool is not None:
                slave = self.pool.take(path, name)
            else:
                slave = Slave.from_fmu(path, name, work_dir=self.work_dir, model=self.plan.models.get(name),
                                       call_log=self.fmi_log)
            self.slaves[name] = slave
            self.outputs[name] = [v.name for v in slave.model.modelVariables
                                  if v.causality == "output"]
        self.checkpoint("instantiating the FMUs")
        for name, slave in self.slaves.items():
            incoming = [c for c in self.plan.connections if c.target == name]
            connected = {c.input for c in incoming}
            own = [d for d in self.plan.disturbances if d.component == name]
            real_inputs = {v.name for v in slave.model.modelVariables
                           if v.type == "Real" and v.causality == "input"}
            self.driven[name] = [d for d in own if d.variable in real_inputs - connected]
            self.set_apart[name] = [d for d in own if d not in self.driven[name]]
            inputs = [c.input for c in incoming] + [d.variable for d in self.driven[name]]
            self.exchanges[name] = slave.exchange(self.outputs[name], inputs)
            self.sources[name] = [(c.source, self.outputs[c.source].index(c.output)) for c in incoming]
            self.values[name] = [0.0] * len(self.outputs[name])

    def close(self) -> None:
        for slave in self.slaves.values():
            try:
                if not slave.fatal:
                    slave.terminate()
            except CosimError:
                pass
            finally:
                if self.pool is not None:
                    self.pool.give(slave)  # reset and kept for the next run, or freed
                else:
                    slave.free()

    def output(self, name: str, variable: str) -> Any:
        """The latest value of one output."""
        return self.values[name][self.outputs[name].index(variable)]

    def publish(self, name: str) -> None:
        self.values[name] = self.exchanges[name].read()

    def inputs(self, name: str, t: float, values: dict[str, list[Any]] | None = None) -> list[float]:
        """What the exchange writes at ``t``: connected inputs, then the disturbances written with them.

        The connected inputs come from ``values`` (default: the latest outputs).
        """
        source = self.values if values is None else values
        inputs = [source[s][i] for s, i in self.sources[name]]
        if self.driven[name]:
            inputs += [d.value(t, 0.0) for d in self.driven[name]]
        return inputs

    def feed(self, name: str, t: float, values: dict[str, list[Any]] | None = None) -> None:
        """Write the :meth:`inputs` at ``t``, then set the disturbances set apart."""
        self.exchanges[name].write(self.inputs(name, t, values))
        if self.set_apart[name]:
            self.slaves[name].set({d.variable: d.value(t, 0.0) for d in self.set_apart[name]})


def simulate(plan: Plan, progress: Callable[[float], None] | None = None, *,
             stop: Callable[[], str | None] | None = None, sink: Any = None,
             work_dir: Path | None = None, pool: Pool | None = None, as_array: bool = False,
             fmi_log: Callable[[str], None] | None = None, keep_rows: bool = True) -> RunResult:
    """Run the plan; see the module docstring.

    Parameters
    ----------
    plan : Plan
        What to run (:func:`prepare`).
    progress : callable, optional
        Called with the fraction done after each step.
    stop : callable, optional
        Asked at every communication point, and between the FMI calls that
        instantiate and initialize the FMUs; a reason (e.g. ``"SIGINT"``)
        ends the run there with status ``interrupted``.
    sink : object, optional
        Receives the results as they are recorded: ``sink.header(columns)``
        once, then ``sink.row(t, values)`` at every communication point.
    work_dir : Path, optional
        Where the FMUs are extracted (None: the system's temporary folder).
    pool : cosim.fmi.pool.Pool, optional
        Where the FMUs are extracted once and the instances come from and
        go back to (reset) after the run, instead of being made and freed
        (``work_dir`` is then not used).
    as_array : bool
        Record the rows as numpy arrays (``RunResult.blocks``; read them with
        ``values`` and ``series``) instead of lists of floats in ``rows``:
        the same numbers, without a Python float for each (a sweep's cases).
    fmi_log : callable, optional
        Receives a line for every FMI call and every message of an FMU (``--fmi-logging``, see
        :class:`cosim.fmi.fmu.Slave`); the steps are then taken in Python (the C loop logs nothing).
        Not with ``pool``.
    keep_rows : bool
        Keep every row in the result (False: only its running values, what the summary reads; the
        rows go to ``sink`` only, and the run's memory does not grow with its length).

    Raises
    ------
    FmuCallError
        When an FMI call fails other than by a terminating Discard; the
        exception's ``result`` attribute holds the results recorded so far.
    CosimError
        Whatever ``sink`` raises (e.g. :class:`~cosim.errors.ResultsError`
        on a full disk), with ``result`` attached as for an FMI failure.
    """
    result = RunResult(name=plan.name, algorithm=plan.algorithm, step=plan.step, as_array=as_array,
                       kept=keep_rows)
    run = _Run(plan, work_dir, stop, pool, fmi_log)
    wall = time.perf_counter()
    result.last_step = communication_points(plan.start_time, plan.stop_time, plan.step)[1]
    stepping = None
    try:
        run.open()
        order = _feedthrough_order(run.slaves)
        result.columns = [f"{n}.{v}" for n in run.slaves for v in run.outputs[n]]
        result.columns += [f"{d.component}.{d.variable}" for d in plan.disturbances]
        result.info = column_info(plan.models or {n: s.model for n, s in run.slaves.items()}, result.columns)
        if sink is not None:
            sink.header(result.columns, [c.type for c in result.info[1:]])
        _initialize(run, order, plan)
        _record(result, run, plan, plan.start_time, sink)
        stepping = time.perf_counter()
        _stepping(run, order, plan, result, sink, stop, progress)
        result.step_time = time.perf_counter() - stepping
    except _Interrupted as interrupted:  # before the first step
        result.status, result.message = "interrupted", str(interrupted)
    except CosimError as err:  # an FMI call failed, or the results could not be written
        result.status, result.message = "error", str(err)
        err.result = result
        if isinstance(err, FmuCallError):
            err.stepping = stepping is not None
        raise
    finally:
        for name, slave in run.slaves.items():
            result.log.extend((name, m.status, m.text) for m in slave.messages)
        run.close()
        result.wall_time = time.perf_counter() - wall
    return result


def _initialize(run: _Run, order: list[str], plan: Plan) -> None:
    for name, slave in run.slaves.items():
        slave.setup(plan.start_time, stop_time=plan.stop_time)
        values = dict(plan.parameters.get(name, {}))
        values.update({d.variable: d.value(plan.start_time, 0.0)
                       for d in plan.disturbances if d.component == name})
        if values:
            slave.set(values)
        run.checkpoint("initializing the FMUs")
    for name in order:
        run.feed(name, plan.start_time)
        run.slaves[name].exit_initialization()
        run.publish(name)
        run.checkpoint("initializing the FMUs")
    for name in order:  # inputs from components initialized later
        run.feed(name, plan.start_time)
    for name in order:
        run.publish(name)


def _step(run: _Run, order: list[str], plan: Plan, t: float, h: float, result: RunResult, sink: Any) -> bool:
    """One communication step; True if the run ended (a component terminated)."""
    jacobi = plan.algorithm == "jacobi"
    if jacobi:  # every component's inputs from the outputs at t, then every step
        snapshot = dict(run.values)
        for name in order:
            run.feed(name, t, snapshot)
    values, exchanges, sources, driven, set_apart = run.values, run.exchanges, run.sources, run.driven, \
        run.set_apart
    stepped: dict[str, list[float]] = {}  # Jacobi: the outputs at t + h, taken once all have stepped
    for name in order:
        inputs: list[float] = []  # already written (Jacobi, disturbances set apart)
        if not jacobi:
            if set_apart[name]:
                run.feed(name, t)
            else:  # run.inputs, inlined: this is the master's inner loop
                inputs = [values[s][i] for s, i in sources[name]]
                if driven[name]:
                    inputs += [d.value(t, 0.0) for d in driven[name]]
        outcome, out = exchanges[name].cycle(inputs, t, h)
        if out is None:
            _ended(run, name, outcome, t, h, plan, result, sink)
            return True
        if jacobi:
            stepped[name] = out
        else:  # Gauss-Seidel: the next component takes these
            values[name] = out
    if jacobi:
        values.update(stepped)
    return False


def _ended(run: _Run, name: str, outcome: Any, t: float, h: float, plan: Plan, result: RunResult,
           sink: Any) -> None:
    """A step of ``name`` from ``t`` was discarded: how the run ended, and the row of the time it reached.

    ``name``'s outputs hold fmi2LastSuccessfulTime (a fall's time); that time gets a row if it lies
    in the step, after ``t``, with the other components' outputs as they were at ``t`` (held: those that
    stepped on to ``t + h`` before it hold another time's values).  A component that reached no time
    beyond ``t`` adds no row: the row at ``t`` is the run's last.
    """
    run.publish(name)
    result.status = "terminated" if outcome.terminated else "discarded"
    result.message = f"{name}: {outcome.message}"
    fallen = "fallen" in run.outputs[name] and run.output(name, "fallen")
    reached = outcome.time
    t_end = reached if reached is not None and t < reached <= t + h * (1 + 1e-12) else None
    if fallen:
        result.fell, result.fall_time = True, t_end if t_end is not None else t
    if t_end is None:
        return
    last = result.last_row  # the row at t
    at = 0
    for component, outputs in run.outputs.items():  # the row's order: each component's outputs
        if component != name:
            run.values[component] = list(last[at:at + len(outputs)])
        at += len(outputs)
    _record(result, run, plan, t_end, sink)


def _record(result: RunResult, run: _Run, plan: Plan, t: float, sink: Any = None) -> None:
    row: list[float] = []
    for values in run.values.values():  # floats already (cosim.fmi.fmu.Exchange.read), in the slaves' order
        row += values
    if plan.disturbances:
        row += [d.value(t, 0.0) for d in plan.disturbances]
    result.record([t], [row])
    if sink is not None:
        sink.row(t, row)


def _stepping(run: _Run, order: list[str], plan: Plan, result: RunResult, sink: Any,
              stop: Callable[[], str | None] | None, progress: Callable[[float], None] | None) -> None:
    """Every communication step, in C (:mod:`.native`) where it can, else in Python: the same rows."""
    start, h = plan.start_time, plan.step
    n_full, last = communication_points(start, plan.stop_time, h)
    n_steps = n_full + (last is not None)
    clock = Clock(start, h)
    stepper = _stepper(run, order, plan, clock, n_full)
    k = 0
    while k <= n_full:
        if k == n_full and last is None:
            return
        t = clock.t(k)
        reason = stop() if stop is not None else None
        if reason:
            result.status, result.message = "interrupted", f"interrupted by {reason} at t = {t!r} s"
            return
        if k == n_full:  # a last, shorter step to end at the stop time
            if not _step(run, order, plan, t, last, result, sink):
                _record(result, run, plan, plan.stop_time, sink)
                if progress is not None:
                    progress(1.0)
            return
        if stepper is not None:
            k, ended = _native_steps(stepper, run, plan, result, sink, clock, k, n_full)
            if ended:
                return
        else:
            if _step(run, order, plan, t, h, result, sink):
                return
            k += 1
            _record(result, run, plan, clock.t(k), sink)
        if progress is not None:
            progress(k / n_steps)


def _stepper(run: _Run, order: list[str], plan: Plan, clock: Clock, n_full: int) -> Any:
    """The C loop for this run, or None where the Python loop must step it."""
    if (run.fmi_log is not None or native.library() is None or any(run.set_apart.values())
            or not clock.exact_in_doubles(n_full + 1) or n_full == 0):
        return None
    return native.Stepper(run, order, plan.disturbances, plan.algorithm == "jacobi", clock.s, clock.q,
                          clock.scale, plan.step, n_full)


def _native_steps(stepper: Any, run: _Run, plan: Plan, result: RunResult, sink: Any, clock: Clock, k: int,
                  n_full: int) -> tuple[int, bool]:
    """Steps from ``k`` in C until a disturbance switches, a slice of time is over, a fall or a failure.

    Returns the next step's number and whether the run ended (a fall; a failure raises as
    :func:`_step` does, after the rows recorded before it).
    """
    disturbances = plan.disturbances
    t = clock.t(k)
    now = [d.value(t, 0.0) for d in disturbances]
    switch = clock.next_switch(k, n_full, disturbances) if disturbances else None
    after = [d.value(clock.t(switch), 0.0) for d in disturbances] if switch is not None else now
    count = (n_full if switch is None else switch) - k
    as_array = result.as_array or not result.kept  # rows not kept: not a Python float made for each value
    outcome, times, rows = stepper.steps(k, count, now, -1 if switch is None else switch, after, as_array)
    result.record(times, rows)
    if sink is not None:
        for t_row, row in zip(times, rows):
            sink.row(t_row, row.tolist() if as_array else row)
    k += len(times)
    for slave in run.slaves.values():  # as the Python loop leaves them: the end of the last step
        slave.time = clock.t(k - 1) + plan.step if k > 0 else slave.time
    if outcome in (native.DONE, native.SLICE):
        return k, False
    state = stepper.state
    name = stepper.names[state.which]
    slave, t = run.slaves[name], clock.t(k)
    function = native.FUNCTIONS[state.function]
    if outcome == native.DISCARD:
        _ended(run, name, slave.discarded(), t, plan.step, plan, result, sink)
        return k, True
    if function == "fmi2DoStep":
        slave.time = t
    elif function != "fmi2SetReal":
        slave.time = t + plan.step
    run.exchanges[name].check(function, state.status, state.since)  # raises
    msg = f"{name}: {function} returned {state.status} without an error"  # check raises for status > 1
    raise CosimError(msg)
