"""ricecal: calibrate DEM parameters of grain from angle-of-repose tests with LIGGGHTS."""

__version__ = "0.1.0"
