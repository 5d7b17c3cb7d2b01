"""The co-simulation engine: a scenario checked against the system into a plan, and the plan stepped.

:mod:`.scenario` and :mod:`.input_file` read what a run asks for; :mod:`.plan` checks it against the
FMUs in one pass (connections, values, times) into a :class:`~.plan.Plan`; :mod:`.clock` gives the
communication points as exact decimals; :mod:`.master` instantiates, initializes and steps the FMUs (in
Python, or in the C loop of :mod:`.native`) into a :class:`~.result.RunResult` (:mod:`.result`), whose
columns :mod:`.columns` describes; :mod:`.libcosim` runs a package in OSP libcosim for comparison.
"""
