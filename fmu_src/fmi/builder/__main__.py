"""``python -m bicycle_fmi.builder``: build the FMUs and the system packages (see :mod:`.command`)."""

from .command import main

raise SystemExit(main())
