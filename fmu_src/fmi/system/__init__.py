"""The system package (SSP 1.0) that connects the FMUs: its vocabulary and checks, and writing it.

:mod:`.ssp`: namespaces, types and the checks against the FMUs' model
descriptions; :mod:`.write`: ``write_ssp`` and ``write_ssv``.

The builder writes ``BicycleRider.ssp`` with :func:`.write.write_ssp`; the
master (``cosim.ssp``) reads and validates packages with the same checks.
"""
