"""``python -m cosim``."""

from .cli import main

raise SystemExit(main())
