"""Sweeps: many co-simulations of one scenario over axes of values, run on Dask, and their results.

:mod:`.file` reads a sweep file into a :class:`~.file.Sweep` and its cases; :mod:`.cases` runs cases
in a worker (one chunk per Dask task, the FMUs from the worker's pool) and gives each its row;
:mod:`.cluster` starts or connects the Dask cluster and hands it the chunks; :mod:`.run` runs a sweep
end to end (:func:`~.run.run_sweep`); :mod:`.report` writes its table, series and picture,
:mod:`.page` its page.
"""
