"""The contacts of a snapshot: overlapping spheres of different clumps, and spheres on the plate."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ricecal.errors import InputError
from ricecal.model.particles import Particles


@dataclass(frozen=True)
class Contacts:
    """Every contact of one snapshot, SI units.

    Attributes
    ----------
    i, j : numpy.ndarray
        Sphere indices of each grain–grain contact (the two spheres belong to different clumps).
    overlap_m : numpy.ndarray
        r_i + r_j - |x_i - x_j| (> 0).
    normal : numpy.ndarray
        (n, 3) unit vectors from sphere j to sphere i.
    point_m : numpy.ndarray
        (n, 3) contact points, mid-overlap on the line of centres.
    plate : numpy.ndarray
        Indices of the spheres that touch the plate z = ``plate_z_m``.
    plate_overlap_m, plate_point_m : numpy.ndarray
        Their overlap with the plate and contact point (below the sphere's centre, on the plate).
    """

    i: np.ndarray
    j: np.ndarray
    overlap_m: np.ndarray
    normal: np.ndarray
    point_m: np.ndarray
    plate: np.ndarray
    plate_overlap_m: np.ndarray
    plate_point_m: np.ndarray


def find_contacts(particles: Particles, plate_z_m: float = 0.0, what: str = "contacts") -> Contacts:
    """The grain–grain and grain–plate contacts of a snapshot with ``mol`` (clump ids).

    Raises
    ------
    InputError
        The snapshot has no ``mol`` column (``what`` names the caller in the message).
    """
    if particles.mol is None:
        raise InputError(f"{what}: the dump has no `mol` column; dump `id mol x y z radius`")
    pos, rad, mol = particles.positions_m, particles.radii_m, particles.mol
    pairs = cKDTree(pos).query_pairs(2.0 * float(rad.max()), output_type="ndarray") if len(pos) \
        else np.zeros((0, 2), int)
    i, j = pairs[:, 0], pairs[:, 1]
    d = pos[i] - pos[j]
    dist = np.linalg.norm(d, axis=1)
    overlap = rad[i] + rad[j] - dist
    keep = (mol[i] != mol[j]) & (overlap > 0)
    i, j, d, dist, overlap = i[keep], j[keep], d[keep], dist[keep], overlap[keep]
    normal = d / dist[:, None]
    point = pos[i] - normal * (rad[i] - overlap / 2)[:, None]
    plate = np.flatnonzero(pos[:, 2] - plate_z_m < rad)
    plate_point = np.column_stack([pos[plate, 0], pos[plate, 1], np.full(len(plate), plate_z_m)])
    return Contacts(i, j, overlap, normal, point, plate, rad[plate] - (pos[plate, 2] - plate_z_m), plate_point)
