"""The system a run co-simulates: its SSP package, where the built FMUs are, and the parameter sets.

:mod:`.ssp` reads and validates a system package against its FMUs (and writes one through the FMI
layer); :mod:`.dist` finds the built FMUs and system packages (``--dist``, ``./dist``, the per-user
cache, built into once); :mod:`.parameters` holds the bundled parameter sets (``cosim/parameters``),
their one table of labels, and the reading of ``--set`` and ``--parameters``.
"""
