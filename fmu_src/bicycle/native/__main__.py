"""``python -m bicycle.native``: build the native kernel next to its sources."""

from . import main

raise SystemExit(main())
