"""Simulation: state points, the LIGGGHTS deck (writer), the launcher (profile), the reader, the run store.

ASE's split: :mod:`~ricecal.sim.deck` writes the input of one state point,
:mod:`~ricecal.sim.launcher` starts LIGGGHTS as the site settings (:mod:`~ricecal.sim.site`) say,
:mod:`~ricecal.sim.results` reads what it left into ``result.json``. :mod:`~ricecal.sim.store`
keeps one folder per state-point hash; :mod:`~ricecal.sim.runner` runs what is not done yet.
"""
