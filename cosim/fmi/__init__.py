"""One FMU in this process: its archive extracted and checked, one slave driven through FMI, and the pool.

:mod:`.archive` unpacks an FMU (or a system package) within limits and checks its binaries before they
are loaded; :mod:`.fmu` extracts an FMU once (:func:`~.fmu.unpack`) and makes a :class:`~.fmu.Slave`
of the extracted folder, whose every FMI call's status is checked, with the :class:`~.fmu.Exchange` a
master makes at every step; :mod:`.pool` keeps the extracted FMUs and reset instances of a process for
its next run (a sweep's worker).  Nothing here knows of systems, scenarios or results.
"""
