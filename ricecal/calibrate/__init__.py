"""Calibration: designs of experiments, response-surface analysis, the paper's chain, the adaptive search, reports.

:mod:`~ricecal.calibrate.doe` holds one pure function per design family,
:mod:`~ricecal.calibrate.analysis` the effects, ANOVA and quadratic surfaces,
:mod:`~ricecal.calibrate.verdict` the verification's interval and its verdict on the 3 % criterion,
:mod:`~ricecal.calibrate.chain` the Plackett-Burman -> steepest ascent -> CCD -> target -> verification
chain that ``ricecal run`` drives for a design with a ``campaign:`` section.
"""
