"""The physical model of a test: grain and clump, rig, the nine factors, contact, the design file.

Nothing here runs LIGGGHTS or reads its output. :mod:`ricecal.model.design` loads and validates a
design YAML once, into frozen dataclasses that every later stage takes.
"""
