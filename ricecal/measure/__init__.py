"""The instrument: a pile's profile and angle of repose, from a dump or a photograph, and discharge curves.

A simulated pile (:mod:`ricecal.measure.profile`, from particles) and a photographed one
(:mod:`ricecal.measure.photo`) end in the same :class:`~ricecal.measure.pile.PileProfile` and the
same slope fit (:func:`ricecal.measure.profile.fit_flanks`). The instrument knows nothing of runs:
:mod:`ricecal.sim` measures each finished run with it.
"""
