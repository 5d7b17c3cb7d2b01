"""The FMI boundary of the project's FMUs: everything FMI, nothing of physics.

* ``front/``: the FMI front in C, the binary a host loads (calling
  sequence, pointers, variables and values, the mirror, FMU states,
  finding and starting Python, the native step);
* :mod:`.slave`: the base class of the pythonfmu slaves (variables and
  model structure, the FMI entry points, the mirror, FMU states);
* :mod:`.models`: the two FMUs' slaves, thin (variables, and calls into
  ``bicycle`` and ``rider``), with the scripts pythonfmu loads;
* :mod:`.builder`: builds the FMUs, their documentation, the system
  package and the cross-check files.

Installed as the package ``bicycle_fmi``; inside each FMU, its model and
the slave base class are the package ``<prefix>_fmi`` (``bicycle_fmu_fmi``,
``rider_fmu_fmi``).  Nothing here is imported with the package.
"""
