"""``python -m cosim.engine.native``: build the master's stepping loop next to its sources."""

from . import main

raise SystemExit(main())
