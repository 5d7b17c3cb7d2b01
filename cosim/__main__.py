"""``python -m cosim``: the command line (:mod:`cosim.cli`)."""

from ._safe_path import without_current_folder

without_current_folder()  # before anything else is imported

from .cli import main  # noqa: E402

if __name__ == "__main__":  # not when a process of the run's (the pictures' painter) imports this module
    raise SystemExit(main())
