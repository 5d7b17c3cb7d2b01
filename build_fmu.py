"""``python -m bicycle_fmi.builder`` (``--help``) on this checkout's sources: its FMUs and system packages."""
from pathlib import Path

from bicycle_fmi.builder.command import main

raise SystemExit(main(checkout=Path(__file__).resolve().parent))
