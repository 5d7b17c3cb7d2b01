"""What a run looks like: its PNG pictures and GIF, the process that draws them, its page, their titles.

:mod:`.plots` draws the time histories, the top view and the animation; :mod:`.painter` draws the two
PNGs in a process of its own while the run steps; :mod:`.ride_page` writes the run's page (the bicycle
in 3D, plotly); :mod:`.caption` says in words what ran; :mod:`.roles` finds which recorded columns play
which part.  Importing this package imports none of them: the painter's process starts with the
standard library only.
"""
