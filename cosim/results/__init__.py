"""A run's results on disk: the CSV as the run goes, the JSON summary, Parquet and MAT, each written whole.

:mod:`.files` checks and holds a results folder, streams the CSV row by row, writes the summary and
every other file whole or not at all; :mod:`.formats` writes the time histories as Parquet and as MAT
files with their units.  They read a run through :class:`cosim.engine.result.RunResult` and
:mod:`cosim.engine.columns` only.
"""
