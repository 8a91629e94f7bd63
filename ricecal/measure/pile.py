"""The pile-profile type shared by the dump path and the photo path.

Both a simulated pile (particles from a dump) and a photographed pile end in a
:class:`PileProfile`: the height of the pile's upper boundary above the plate as a
function of the horizontal coordinate in the camera's plane. The same slope fit
(:func:`ricecal.measure.profile.fit_flanks`) turns either into an angle of repose.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class PileProfile:
    """Upper boundary of a pile, h(x), seen from the front.

    Parameters
    ----------
    x_mm : numpy.ndarray
        Horizontal coordinate in the camera plane, mm, increasing to the right, with
        0 on the pile axis. Sorted ascending. ``x < 0`` is the left flank.
    h_mm : numpy.ndarray
        Height of the boundary above the plate at ``x_mm``, mm; NaN where there is no pile.
    source : str
        ``"dump"`` (from particles), ``"photo"`` (from an image) or ``"azimuthal"``
        (azimuth-averaged radial profile mirrored onto ±r).
    resolution_mm : float
        Bin width or pixel size, mm.
    axis_x_mm : float
        Position of the pile axis in the original frame (simulation x or image column
        times scale), mm.
    meta : dict
        Free-form provenance (file name, threshold, plate row, ...).
    """

    x_mm: np.ndarray
    h_mm: np.ndarray
    source: str
    resolution_mm: float
    axis_x_mm: float = 0.0
    meta: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        x = np.asarray(self.x_mm, dtype=float)
        h = np.asarray(self.h_mm, dtype=float)
        if x.ndim != 1 or x.shape != h.shape:
            raise ValueError("PileProfile: x_mm and h_mm must be 1-D arrays of equal length")
        object.__setattr__(self, "x_mm", x)
        object.__setattr__(self, "h_mm", h)

    @property
    def height_mm(self) -> float:
        """Maximum boundary height above the plate, mm (0 for an empty profile)."""
        finite = np.isfinite(self.h_mm)
        return float(np.max(self.h_mm[finite])) if finite.any() else 0.0
