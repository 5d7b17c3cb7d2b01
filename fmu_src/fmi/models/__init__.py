"""The FMUs' slaves, one module each (``bicycle``: Bicycle.fmu, ``rider``: Rider.fmu), and their scripts.

``bicycle_fmu.py`` and ``rider_fmu.py`` are the scripts pythonfmu loads; they
run only inside an FMU (or its build's staging folder), where this package
is ``<prefix>_fmi.models``.
"""
