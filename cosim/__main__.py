"""``python -m cosim``: the command line (:mod:`cosim.cli`)."""

from .cli import main

if __name__ == "__main__":  # not when a process of the run's (the pictures' painter) imports this module
    raise SystemExit(main())
