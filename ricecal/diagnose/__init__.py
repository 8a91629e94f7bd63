"""Diagnosis: compare a calibrated model with a recording, locate the misfit, name the missing physics.

:mod:`~ricecal.diagnose.observables` is the common currency of recordings and simulations,
:mod:`~ricecal.diagnose.synth` makes recordings from simulations, and
:mod:`~ricecal.diagnose.diagnosis` runs ``ricecal diagnose``.
"""
