"""Counting the calls the FMI front's bridge makes on a Python slave running in the test's own process."""

from __future__ import annotations

import gc

# the slave's entry points the bridge calls (pythonfmu's Fmi2Slave and the project's FmiSlave)
ENTRY_POINTS = ("get_real", "get_boolean", "get_integer", "get_string", "set_real", "set_integer",
                "set_boolean", "set_string", "do_step", "setup_experiment", "enter_initialization_mode",
                "exit_initialization_mode", "terminate", "restart", "_get_fmu_state", "_set_fmu_state")


def python_slave(kind: str) -> object:
    """The newest slave of class ``kind`` in this process (pythonfmu gives each a uuid1)."""
    gc.collect()
    found = [o for o in gc.get_objects() if type(o).__name__ == kind and hasattr(type(o), "do_step")]
    assert found, f"no {kind} slave in this process"
    return max(found, key=lambda o: o.guid.time)


class Counter:
    """Counts the calls of ``names`` on a slave (the instance attributes shadow the methods)."""

    def __init__(self, slave: object, names: tuple[str, ...] = ENTRY_POINTS) -> None:
        self.names = names
        self.calls = dict.fromkeys(names, 0)
        for name in names:
            method = getattr(slave, name)

            def counted(*args, _method=method, _name=name):
                self.calls[_name] += 1
                return _method(*args)
            setattr(slave, name, counted)

    def none(self) -> dict[str, int]:
        """What ``calls`` is when no call came."""
        return dict.fromkeys(self.names, 0)
