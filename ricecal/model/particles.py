"""Particle snapshot type produced by the dump and VTK readers."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Particles:
    """Spheres of one snapshot, in SI units as LIGGGHTS writes them.

    Parameters
    ----------
    positions_m : numpy.ndarray
        (N, 3) sphere centres, m. The plate is the plane z = 0, the funnel axis x = y = 0.
    radii_m : numpy.ndarray
        (N,) sphere radii, m.
    mol : numpy.ndarray or None
        (N,) clump (multisphere body) id of each sphere, or None if not written.
    atom_type : numpy.ndarray or None
        (N,) LIGGGHTS atom type of each sphere (1 = rice).
    velocities_m_s : numpy.ndarray or None
        (N, 3) velocities, m/s, or None.
    timestep : int
        LIGGGHTS step of the snapshot.
    meta : dict
        Provenance (file name, format).
    """

    positions_m: np.ndarray
    radii_m: np.ndarray
    mol: np.ndarray | None = None
    atom_type: np.ndarray | None = None
    velocities_m_s: np.ndarray | None = None
    timestep: int = 0
    meta: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        pos = np.asarray(self.positions_m, dtype=float).reshape(-1, 3)
        rad = np.asarray(self.radii_m, dtype=float).reshape(-1)
        if pos.shape[0] != rad.shape[0]:
            raise ValueError("Particles: positions and radii differ in length")
        object.__setattr__(self, "positions_m", pos)
        object.__setattr__(self, "radii_m", rad)

    def __len__(self) -> int:
        return int(self.radii_m.shape[0])

    @property
    def n_clumps(self) -> int:
        """Number of distinct clumps (bodies); spheres count if ``mol`` is absent."""
        if self.mol is None:
            return len(self)
        return int(np.unique(self.mol).size)
