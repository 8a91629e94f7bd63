"""The rolling-friction lever arm of a clump: EDEM's standard model against LIGGGHTS' cdt.

Both codes apply a constant torque of size mu_r F_n x (a length) against rotation at every
contact, but the length differs:

- EDEM's *standard rolling friction* (the default, and the paper's EDEM 2018) uses R_i, "the
  distance of the contact point from the centre of mass" of the particle (Altair EDEM help,
  "Standard Rolling Friction Model"). On a multi-sphere grain that is up to half its length.
- LIGGGHTS 3.8 ``rolling_friction cdt`` (and ``epsd2``'s cap) uses the contacting *spheres'*
  radius: r_i r_j / (r_i + r_j) between two particles, r_i against a wall
  (``src/rolling_model_cdt.h``, ``reff``), whatever clump the sphere belongs to.

So the same mu_r gives EDEM a larger rolling torque. :func:`rolling_levers` measures by how
much, for a clump, averaged over its exposed surface (every surface point equally likely to
touch): ``pair_ratio`` = mean R_i / mean r_i r_j/(r_i + r_j) (partner sphere drawn the same
way from another grain), ``wall_ratio`` = mean R_i / mean r_i. With ``contact.rolling_lever:
edem`` the deck multiplies the rice–rice and rice–steel rolling coefficients by them, so
EDEM-calibrated values keep EDEM's mean torque. It is a mean-torque match: EDEM's torque also
follows each particle's own rotation, LIGGGHTS' the relative rotation of the two.

The clump's spheres are collinear, so at each x the union's cross-section is the widest
sphere's disc, and the exposed surface is that sphere's zone: area 2 pi r dx (Archimedes),
which :func:`ricecal.model.grain.axial_envelope` already splits into pieces. The integrals are exact up
to the Gauss-Legendre rule on each piece.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ricecal.model.grain import Clump, axial_envelope

#: Gauss-Legendre rule per envelope piece (R is the square root of a linear function of x there).
_GL_X, _GL_W = np.polynomial.legendre.leggauss(16)

#: ``contact.rolling_lever`` values: LIGGGHTS' own sphere radius, or EDEM's standard lever.
ROLLING_LEVERS = ("sphere", "edem")


@dataclass(frozen=True)
class RollingLevers:
    """Mean rolling-friction lever arms of a clump (or a mixture), mm, and their ratios.

    Attributes
    ----------
    com_lever_mm : float
        Mean distance of an exposed surface point from the grain's centre of mass (EDEM's R_i).
    pair_radius_mm : float
        Mean r_i r_j / (r_i + r_j) of two exposed surface points of two grains (LIGGGHTS cdt).
    wall_radius_mm : float
        Mean sphere radius under an exposed surface point (LIGGGHTS cdt against a wall).
    """

    com_lever_mm: float
    pair_radius_mm: float
    wall_radius_mm: float

    @property
    def pair_ratio(self) -> float:
        """EDEM torque / LIGGGHTS cdt torque at the same mu_r, grain–grain contacts."""
        return self.com_lever_mm / self.pair_radius_mm

    @property
    def wall_ratio(self) -> float:
        """EDEM torque / LIGGGHTS cdt torque at the same mu_r, grain–wall contacts."""
        return self.com_lever_mm / self.wall_radius_mm

    def rice_rice(self, mu_r: float) -> float:
        """The LIGGGHTS coefficient for EDEM's grain–grain ``mu_r``: ``mu_r`` x :attr:`pair_ratio`,
        to the 6 significant digits the deck writes."""
        return float(f"{mu_r * self.pair_ratio:.6g}")

    def rice_steel(self, mu_r: float) -> float:
        """The LIGGGHTS coefficient for EDEM's grain–wall ``mu_r`` (funnel, gate, plate): ``mu_r`` x
        :attr:`wall_ratio`, to the 6 significant digits the deck writes."""
        return float(f"{mu_r * self.wall_ratio:.6g}")


def _surface(clump: Clump) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quadrature of the exposed surface: weights (mm^2), lever to the centre of mass (mm), sphere radius (mm)."""
    xc = clump.centroid_x_mm
    ws, levers, radii = [], [], []
    for x0, x1, ck, rk in axial_envelope(np.array(clump.centres_mm), np.array(clump.radii_mm)):
        x = 0.5 * (x1 - x0) * _GL_X + 0.5 * (x0 + x1)
        ws.append(2.0 * math.pi * rk * 0.5 * (x1 - x0) * _GL_W)  # zone area 2 pi r dx
        levers.append(np.sqrt(np.maximum((x - xc) ** 2 + rk * rk - (x - ck) ** 2, 0.0)))
        radii.append(np.full_like(x, rk))
    return np.concatenate(ws), np.concatenate(levers), np.concatenate(radii)


def rolling_levers(clumps: Sequence[Clump], number_fractions: Sequence[float] | None = None) -> RollingLevers:
    """Mean rolling levers of grains drawn from ``clumps`` in ``number_fractions`` (default: equal).

    A contact point is drawn uniformly from the exposed surface of all grains together (a
    grain's weight: its number fraction times its exposed area); a pair's partner point
    independently the same way.

    Parameters
    ----------
    clumps : sequence of Clump
        The grain templates.
    number_fractions : sequence of float, optional
        Number share of each template.

    Returns
    -------
    RollingLevers
    """
    fr = np.full(len(clumps), 1.0 / len(clumps)) if number_fractions is None else np.asarray(number_fractions, float)
    w, lev, rad = [], [], []
    for clump, f in zip(clumps, fr):
        wi, li, ri = _surface(clump)
        w.append(f * wi)
        lev.append(li)
        rad.append(ri)
    w, lev, rad = np.concatenate(w), np.concatenate(lev), np.concatenate(rad)
    p = w / w.sum()
    pair = float(p @ (rad[:, None] * rad[None, :] / (rad[:, None] + rad[None, :])) @ p)
    return RollingLevers(float(p @ lev), pair, float(p @ rad))


__all__ = ["ROLLING_LEVERS", "RollingLevers", "rolling_levers"]


@dataclass(frozen=True)
class PileLevers:
    """EDEM/LIGGGHTS rolling-lever ratios over the contacts of one snapshot (see :func:`pile_levers`).

    ``*_ratio``: mean EDEM lever / mean LIGGGHTS lever over the contacts; ``*_ratio_force``: the
    same with each contact weighted by its Hertz normal force (∝ sqrt(r_eff) δ^1.5), as the
    torque is.
    """

    n_pair: int
    n_plate: int
    pair_ratio: float
    pair_ratio_force: float
    plate_ratio: float
    plate_ratio_force: float


def pile_levers(particles, plate_z_m: float = 0.0) -> PileLevers:
    """The lever ratios of :class:`RollingLevers`, measured on the contacts of a settled pile.

    :func:`rolling_levers` assumes every exposed surface point equally likely to touch; this
    counts the contacts a dump actually has. Between grains (two spheres of different clumps
    overlapping), EDEM's lever is each contact point's distance from its grain's centre, both
    grains counted, LIGGGHTS' r_i r_j / (r_i + r_j); against the plate (a sphere below
    ``plate_z_m`` + r), the contact point's distance from the centre against r_i. A grain's
    centre is the mean of its spheres' centres, which is its centre of mass for a symmetric
    clump (the paper's).

    Parameters
    ----------
    particles : ricecal.model.particles.Particles
        A snapshot with ``mol`` (clump ids), positions and radii in m.
    """
    from ricecal.model.contacts import find_contacts

    c = find_contacts(particles, plate_z_m, "pile_levers")
    pos, rad, mol = particles.positions_m, particles.radii_m, particles.mol
    _, inverse = np.unique(mol, return_inverse=True)
    centres = np.stack([np.bincount(inverse, weights=pos[:, k]) for k in range(3)], axis=1) / \
        np.bincount(inverse)[:, None]
    com = centres[inverse]
    lever = 0.5 * (np.linalg.norm(c.point_m - com[c.i], axis=1) + np.linalg.norm(c.point_m - com[c.j], axis=1))
    r_eff = rad[c.i] * rad[c.j] / (rad[c.i] + rad[c.j])
    force = np.sqrt(r_eff) * c.overlap_m ** 1.5
    p_lever = np.linalg.norm(c.plate_point_m - com[c.plate], axis=1)
    p_rad = rad[c.plate]
    p_force = np.sqrt(p_rad) * c.plate_overlap_m ** 1.5

    def ratio(num, den, weights):
        return float(np.sum(weights * num) / np.sum(weights * den)) if len(num) else math.nan

    return PileLevers(len(c.i), len(c.plate), ratio(lever, r_eff, np.ones_like(lever)), ratio(lever, r_eff, force),
                      ratio(p_lever, p_rad, np.ones_like(p_lever)), ratio(p_lever, p_rad, p_force))
