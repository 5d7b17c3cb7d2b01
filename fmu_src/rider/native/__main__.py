"""``python -m rider.native``: build the native rider kernel next to its sources."""

from . import main

raise SystemExit(main())
