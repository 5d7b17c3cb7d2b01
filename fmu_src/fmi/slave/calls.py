"""The FMI entry points of a slave: every one guarded, its status told to the front through the log."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

from pythonfmu.enums import Fmi2Causality, Fmi2Status
from pythonfmu.fmi2slave import Fmi2Slave
from pythonfmu.variables import Real

from .mirror import FRONT_CHANNEL, MIRROR_VR

__all__ = ["Calls"]


class Calls:
    """No exception leaves an entry point; a refusal is a message at error level."""

    # -- the FMI entry points ------------------------------------------------------------
    def refuse(self, message: str) -> None:
        """Log ``message`` at error level: the current FMI call returns fmi2Error.

        The caller must leave the instance as it was (a refused call changes nothing).
        While the outputs are being published, a refusal only stops the
        publishing: the front then forwards the getter, which meets it again.
        """
        if self._publishing:
            self._publish_refused = True
            return
        self.log(message, Fmi2Status.error)

    def _warning(self, message: Warning | str, category: type[Warning], *_: Any, **__: Any) -> None:
        self.log(f"{category.__name__}: {message}", Fmi2Status.warning)

    def _guard(self, function: Callable[..., Any], *args: Any, default: Any = None) -> Any:
        """Run one entry point: no exception escapes, Python warnings go to the FMI log.

        Warnings are filtered as the interpreter's filters say (the default:
        once per place), and those shown are logged instead of printed.
        """
        shown = warnings.showwarning
        warnings.showwarning = self._warning
        try:
            self._catch_up()
            return function(*args)
        except Exception as err:  # noqa: BLE001 - every error must reach the FMI log, never the host
            self.refuse(f"{function.__name__}: internal error: {type(err).__name__}: {err}")
            return default
        finally:
            warnings.showwarning = shown

    def refresh_outputs(self) -> None:
        """Bring ``self.outputs`` up to date before they are read (default: nothing to do)."""

    def _get(self, getter: Callable[[Any, list[int]], list[Any]], vrs: list[int]) -> list[Any]:
        self.refresh_outputs()
        return getter(self, vrs)

    def _reals(self) -> tuple[dict[int, tuple[int, Any]], dict[int, str]]:
        """Value reference -> how to read it of every Real, and -> name of the settable ones.

        How to read: (0, name) in ``values``, (1, name) in ``outputs``, (2, getter) a local
        variable (a state derivative), made when asked for.
        """
        if getattr(self, "_real_table", None) is None:
            reals = {vr: v for vr, v in self.vars.items() if isinstance(v, Real)}
            kinds = {Fmi2Causality.output: 1, Fmi2Causality.local: 2}
            self._real_table = (
                {vr: (kinds.get(v.causality, 0), v.getter if v.causality == Fmi2Causality.local else v.name)
                 for vr, v in reals.items()},
                {vr: v.name for vr, v in reals.items() if v.causality not in kinds})
        return self._real_table

    def _get_reals(self, vrs: list[int]) -> list[float]:
        self.refresh_outputs()
        table, values, outputs = self._reals()[0], self.values, self.outputs
        try:
            return [float(values[key]) if kind == 0 else float(outputs.get(key, 0.0)) if kind == 1
                    else float(key()) for kind, key in map(table.__getitem__, vrs)]
        except KeyError as err:
            msg = f"value reference {err.args[0]} is not a Real of this FMU"
            raise TypeError(msg) from None

    def _set_reals(self, vrs: list[int], values: list[float]) -> None:
        names = self._reals()[1]
        try:
            targets = [names[vr] for vr in vrs]
        except KeyError as err:
            msg = f"value reference {err.args[0]} is not a Real parameter or input of this FMU"
            raise TypeError(msg) from None
        for name, value in zip(targets, values):
            self.values[name] = float(value)

    def get_real(self, vrs: list[int]) -> list[float]:  # noqa: D102
        return self._guard(self._get_reals, vrs, default=[0.0] * len(vrs))

    def get_integer(self, vrs: list[int]) -> list[int]:  # noqa: D102
        return self._guard(self._get, Fmi2Slave.get_integer, vrs, default=[0] * len(vrs))

    def get_boolean(self, vrs: list[int]) -> list[bool]:  # noqa: D102
        return self._guard(self._get, Fmi2Slave.get_boolean, vrs, default=[False] * len(vrs))

    def get_string(self, vrs: list[int]) -> list[str]:  # noqa: D102
        return self._guard(self._get, Fmi2Slave.get_string, vrs, default=[""] * len(vrs))

    def set_real(self, vrs: list[int], values: list[float]) -> None:  # noqa: D102
        self._guard(self._set_reals, vrs, values)
        self._publish()

    def set_integer(self, vrs: list[int], values: list[int]) -> None:  # noqa: D102
        self._guard(super().set_integer, vrs, values)
        self._publish()

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:  # noqa: D102
        self._guard(super().set_boolean, vrs, values)
        self._publish()

    def set_string(self, vrs: list[int], values: list[str]) -> None:  # noqa: D102
        if len(vrs) == 1 and vrs[0] == MIRROR_VR:
            self._guard(self._attach_mirror, values[0])
            return
        self._guard(super().set_string, vrs, values)
        self._publish()

    def setup_experiment(self, start_time: float, stop_time: float | None,  # noqa: D102
                         tolerance: float | None) -> None:
        self._guard(self.setup, start_time, stop_time, tolerance)

    def enter_initialization_mode(self) -> None:  # noqa: D102
        self._guard(lambda: None)

    def exit_initialization_mode(self) -> None:
        """Refuse values outside their declared ranges, then :meth:`start`."""
        def check_and_start() -> None:
            problems = self.range_problems()
            if problems:
                self.refuse("fmi2ExitInitializationMode: " + "; ".join(problems))
                return
            self.start()
        self._guard(check_and_start)
        self._publish()

    def terminate(self) -> None:  # noqa: D102
        self._guard(lambda: None)
        self._publish()

    def do_step(self, current_time: float, step_size: float) -> bool:
        """Run :meth:`step`; on a refused step, tell the front the time the outputs hold."""
        self._guard(self._take_inputs)  # after catching up with native steps (every guarded call does)
        done = self._guard(self.step, current_time, step_size, default=False)
        if not done:
            self.log(repr(float(self.current_time())), category=FRONT_CHANNEL)
        self._publish()
        return bool(done)


    # -- what the slaves implement ----------------------------------------------------------
    def setup(self, start_time: float, stop_time: float | None, tolerance: float | None) -> None:
        """fmi2SetupExperiment (the front has checked that the times are finite)."""
        raise NotImplementedError

    def start(self) -> None:
        """fmi2ExitInitializationMode, once the values lie in their ranges."""
        raise NotImplementedError

    def step(self, current_time: float, step_size: float) -> bool:
        """Advance one communication step (True: done, False: refused, Discard and terminate)."""
        raise NotImplementedError

    def current_time(self) -> float:
        """The time the outputs hold."""
        raise NotImplementedError
