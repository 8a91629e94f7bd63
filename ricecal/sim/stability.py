"""Linear stability of LIGGGHTS' time step for clumps in contact: why a run blows up at a given dt.

LIGGGHTS advances a multisphere body with velocity Verlet: the contact forces of step n+1 are
computed from the positions x(n+1) and the half-step velocities v(n+1/2), so for forces
F = -K x - C v the map of (x, v(half-step)) over one step is

    v' = (1 - dt M^-1 C) v - dt M^-1 K x,        x' = x + dt v'.

A step grows a perturbation when the spectral radius of that map exceeds 1. This module builds
M (each clump's mass and inertia tensor), K and C (LIGGGHTS' Hertz-Mindlin ``model hertz
tangential history`` linearised about one snapshot) for the clumps around a chosen set and
returns that radius as a function of dt:

- normal and tangential tangent stiffness S_n = 2 Y* sqrt(R* δ), S_t = 8 G* sqrt(R* δ);
- damping γ = 2 sqrt(5/6) |β| sqrt(S m*), β = ln e / sqrt(ln² e + π²), with m* the *clumps'*
  reduced mass (``fix multisphere`` gives every sphere its clump's mass), R* r1 r2 / (r1 + r2)
  (r1 against the plate);
- each contact acts at its contact point, so it couples to the clump's rotation through the
  lever from the clump's centre of mass.

Tangential contacts are taken as sticking (a sliding contact has no tangential stiffness or
damping; ``tangential=False`` drops them). Rolling friction (``cdt``: a torque of constant
magnitude) has no linear part and is left out; so are funnel and gate contacts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import pandas as pd

from ricecal.errors import InputError
from ricecal.model.contacts import Contacts, find_contacts
from ricecal.model.factors import STEEL_POISSON, STEEL_SHEAR_MODULUS_PA, Factors, youngs_modulus
from ricecal.model.grain import Clump
from ricecal.model.particles import Particles

SQRT_5_6 = math.sqrt(5.0 / 6.0)
#: Growth factors up to 1 + this count as stable: a free body's rigid motion is a Jordan block at
#: eigenvalue 1, which floating point splits by ~1e-8.
GROWTH_TOL = 1e-6


def _beta(restitution: float) -> float:
    """|β| of LIGGGHTS' Hertz damping for a restitution coefficient in (0, 1]."""
    log_e = math.log(restitution)
    return -log_e / math.sqrt(log_e * log_e + math.pi * math.pi)


@dataclass(frozen=True)
class ContactMaterials:
    """Elastic constants (Pa, -) and restitution of rice against rice and against the steel plate."""

    youngs_rice_pa: float
    poisson_rice: float
    restitution_rr: float
    restitution_rs: float
    youngs_steel_pa: float = youngs_modulus(STEEL_SHEAR_MODULUS_PA, STEEL_POISSON)
    poisson_steel: float = STEEL_POISSON

    @classmethod
    def from_factors(cls, f: Factors) -> "ContactMaterials":
        """The materials of a run's nine factors (the plate is stainless steel, as in the deck)."""
        return cls(youngs_modulus(f.shear_modulus_pa, f.poisson_ratio), f.poisson_ratio,
                   f.restitution_rr, f.restitution_rs)

    def effective(self, wall: bool) -> tuple[float, float, float]:
        """(Y*, G*, |β|) of a rice-rice (``wall`` False) or rice-plate contact, as LIGGGHTS combines them."""
        y1, n1 = self.youngs_rice_pa, self.poisson_rice
        y2, n2 = (self.youngs_steel_pa, self.poisson_steel) if wall else (y1, n1)
        y_eff = 1.0 / ((1 - n1 * n1) / y1 + (1 - n2 * n2) / y2)
        g_eff = 1.0 / (2 * (2 - n1) * (1 + n1) / y1 + 2 * (2 - n2) * (1 + n2) / y2)
        return y_eff, g_eff, _beta(self.restitution_rs if wall else self.restitution_rr)


def leapfrog_step(mass: np.ndarray, stiffness: np.ndarray, damping: np.ndarray, dt_s: float) -> np.ndarray:
    """The map of (x, half-step v) over one velocity-Verlet step of M a = -K x - C v (module docstring)."""
    n = len(mass)
    a_k = dt_s * np.linalg.solve(mass, stiffness)
    a_c = np.eye(n) - dt_s * np.linalg.solve(mass, damping)
    return np.block([[np.eye(n) - dt_s * a_k, dt_s * a_c], [-a_k, a_c]])


def leapfrog_growth(mass: np.ndarray, stiffness: np.ndarray, damping: np.ndarray, dt_s: float) -> float:
    """Spectral radius of :func:`leapfrog_step`.

    Above 1 a perturbation grows by that factor per step; for one undamped oscillator the
    boundary is ω dt = 2.
    """
    return float(np.abs(np.linalg.eigvals(leapfrog_step(mass, stiffness, damping, dt_s))).max())


def _skew(r: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


@dataclass(frozen=True)
class ClusterStability:
    """The linearised clumps around a snapshot's chosen clumps (see the module docstring).

    Attributes
    ----------
    bodies : tuple of int
        Clump ids (``mol``) that move; every other clump is held fixed.
    contacts : pandas.DataFrame
        One row per contact: ``kind`` (pair or plate), ``mol_a``, ``mol_b`` (-1: plate),
        ``overlap_um``, ``sn_n_m``, ``st_n_m`` (tangent stiffnesses, N/m), ``gn_n_s_m`` (normal
        damping, N s/m).
    mass, stiffness, damping : numpy.ndarray
        M, K, C over 6 coordinates per body (x, y, z, then rotations), SI units.
    rayleigh_time_s : float
        The run's Rayleigh time, s (the unit of ``dt_fraction``).
    """

    step: int
    bodies: tuple[int, ...]
    contacts: pd.DataFrame
    mass: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    rayleigh_time_s: float

    def growth(self, dt_fraction: float) -> float:
        """Growth factor per step at dt = ``dt_fraction`` x the Rayleigh time (> 1: unstable)."""
        return leapfrog_growth(self.mass, self.stiffness, self.damping, dt_fraction * self.rayleigh_time_s)

    def critical_dt_fraction(self, hi: float = 2.0, tol: float = 1e-4) -> float:
        """Largest dt (in Rayleigh times, up to ``hi``) at which no perturbation grows."""
        lo = 0.0
        if self.growth(hi) <= 1 + GROWTH_TOL:
            return hi
        while hi - lo > tol:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if self.growth(mid) <= 1 + GROWTH_TOL else (lo, mid)
        return lo

    def mode_shares(self, dt_fraction: float) -> pd.DataFrame:
        """Where the fastest-growing mode lives: its share of each body's translation and rotation."""
        n = len(self.mass)
        vals, vecs = np.linalg.eig(leapfrog_step(self.mass, self.stiffness, self.damping,
                                                 dt_fraction * self.rayleigh_time_s))
        k = int(np.argmax(np.abs(vals)))
        x = np.abs(vecs[:n, k]) ** 2
        x /= x.sum()
        nb = range(len(self.bodies))
        return pd.DataFrame({"mol": self.bodies, "translation": [x[6 * b:6 * b + 3].sum() for b in nb],
                             "rotation": [x[6 * b + 3:6 * b + 6].sum() for b in nb],
                             "eigenvalue_real": float(vals[k].real)})


def _frames(p: Particles, clump: Clump, mols: Sequence[int]) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Centre of mass (m) and principal axes (columns, long axis first) of each whole clump in ``mols``."""
    centres = np.asarray(clump.centres_mm) * 1e-3
    offset = (clump.centroid_x_mm * 1e-3) - centres.mean()
    out = {}
    for m in mols:
        pts = p.positions_m[p.mol == m]
        c = pts.mean(axis=0)
        axis = np.linalg.svd(pts - c)[2][0]
        if (pts[-1] - pts[0]) @ axis * (centres[-1] - centres[0]) < 0:  # spheres in id order = template order
            axis = -axis
        t = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        e2 = np.cross(axis, t)
        e2 /= np.linalg.norm(e2)
        out[m] = (c + offset * axis, np.column_stack([axis, e2, np.cross(axis, e2)]))
    return out


def cluster_stability(particles: Particles, core: Sequence[int], clump: Clump, factors: Factors,
                      rayleigh_time_s: float, *, tangential: bool = True, free_neighbours: bool = True,
                      plate_z_m: float = 0.0, contacts: Contacts | None = None) -> ClusterStability:
    """Linearise the contacts around the clumps ``core`` of one snapshot.

    Parameters
    ----------
    particles : Particles
        A ``dump custom`` snapshot with ``id``, ``mol``, ``x y z`` and ``radius`` (SI).
    core : sequence of int
        Clump ids to analyse; with ``free_neighbours`` every whole clump touching one of them moves too.
    clump : Clump
        The run's clump template (one template: the mass and inertia of every body).
    factors : Factors
        The run's nine factors (elastic constants, density, restitution).
    rayleigh_time_s : float
        The run's Rayleigh time, s.
    contacts : Contacts, optional
        :func:`ricecal.model.contacts.find_contacts` of ``particles`` (at ``plate_z_m``), if already found.

    Raises
    ------
    InputError
        No ``mol`` column, a core clump not in the snapshot or not whole, or a clump with a
        different number of spheres than ``clump`` (mixtures are not supported).
    """
    c = find_contacts(particles, plate_z_m, "stability") if contacts is None else contacts
    mol = particles.mol
    counts = pd.Series(mol).value_counts()
    for m in core:
        if counts.get(m, 0) != clump.n_spheres:
            raise InputError(f"stability: clump {m} has {counts.get(m, 0)} spheres in the dump, the template "
                             f"{clump.n_spheres}; choose clumps that lie whole in the dumped region")
    bodies = [int(m) for m in core]
    if free_neighbours:
        mi, mj = mol[c.i], mol[c.j]
        partners = np.concatenate([mj[np.isin(mi, bodies)], mi[np.isin(mj, bodies)]])
        bodies += [int(m) for m in dict.fromkeys(partners.tolist())
                   if int(m) not in bodies and counts[m] == clump.n_spheres]
    index = {m: k for k, m in enumerate(bodies)}
    frames = _frames(particles, clump, bodies)
    m_kg = clump.mass_kg(factors.density_kg_m3)
    inertia = np.diag(clump.principal_inertia_kg_m2(factors.density_kg_m3))
    n = 6 * len(bodies)
    mass, stiff, damp = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
    for m, k in index.items():
        rot = frames[m][1]
        mass[6 * k:6 * k + 3, 6 * k:6 * k + 3] = m_kg * np.eye(3)
        mass[6 * k + 3:6 * k + 6, 6 * k + 3:6 * k + 6] = rot @ inertia @ rot.T
    materials = ContactMaterials.from_factors(factors)
    rad = particles.radii_m
    moving = list(index)
    near = np.flatnonzero(np.isin(mol[c.i], moving) | np.isin(mol[c.j], moving))
    pair = [(int(mol[c.i[k]]), int(mol[c.j[k]]), c.overlap_m[k], c.normal[k], c.point_m[k],
             rad[c.i[k]] * rad[c.j[k]] / (rad[c.i[k]] + rad[c.j[k]]), m_kg / 2) for k in near]
    plate = [(int(mol[c.plate[k]]), None, c.plate_overlap_m[k], np.array([0.0, 0.0, 1.0]), c.plate_point_m[k],
              rad[c.plate[k]], m_kg) for k in np.flatnonzero(np.isin(mol[c.plate], moving))]
    rows = []
    for body_a, body_b, overlap, normal, point, r_eff, m_eff in pair + plate:
        wall = body_b is None
        y_eff, g_eff, beta = materials.effective(wall)
        root = math.sqrt(r_eff * overlap)
        sn, st = 2 * y_eff * root, 8 * g_eff * root
        gn, gt = 2 * SQRT_5_6 * beta * math.sqrt(sn * m_eff), 2 * SQRT_5_6 * beta * math.sqrt(st * m_eff)
        nn = np.outer(normal, normal)
        tt = (np.eye(3) - nn) if tangential else np.zeros((3, 3))
        jac = np.zeros((3, n))
        for body, sign in ((body_a, 1.0), (body_b, -1.0)):
            if body in index:
                k = index[body]
                jac[:, 6 * k:6 * k + 3] += sign * np.eye(3)
                jac[:, 6 * k + 3:6 * k + 6] -= sign * _skew(point - frames[body][0])
        stiff += jac.T @ (sn * nn + st * tt) @ jac
        damp += jac.T @ (gn * nn + gt * tt) @ jac
        rows.append({"kind": "plate" if wall else "pair", "mol_a": body_a, "mol_b": -1 if wall else body_b,
                     "overlap_um": overlap * 1e6, "sn_n_m": sn, "st_n_m": st, "gn_n_s_m": gn})
    return ClusterStability(particles.timestep, tuple(bodies), pd.DataFrame(rows), mass, stiff, damp,
                            float(rayleigh_time_s))


def load_run(run_dir) -> tuple[Clump, Factors, float]:
    """The clump template, factors and Rayleigh time (s) of a run directory of ``ricecal run``.

    Reads ``statepoint.json`` (factors), ``clump.txt`` (the template LIGGGHTS was given) and
    ``result.json`` (``rayleigh_time_s``).

    Raises
    ------
    InputError
        A file is missing or lacks the entry, or the run used several clump templates.
    """
    import json
    from pathlib import Path

    from ricecal.model.grain import read_multisphere

    d = Path(run_dir)
    files = {name: d / name for name in ("statepoint.json", "clump.txt", "result.json")}
    for name, path in files.items():
        if not path.is_file():
            hint = " (a mixture of clump templates is not supported)" if name == "clump.txt" else ""
            raise InputError(f"stability: {path} is missing; give the directory of one run of `ricecal run`{hint}")
    try:
        factors = Factors(**json.loads(files["statepoint.json"].read_text())["statepoint"]["factors"])
        t_r = float(json.loads(files["result.json"].read_text())["rayleigh_time_s"])
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"stability: {d}: statepoint.json factors or result.json rayleigh_time_s "
                         f"unreadable ({exc})") from None
    spheres = read_multisphere(files["clump.txt"])
    return Clump(tuple(spheres[:, 0] * 1e3), tuple(spheres[:, 3] * 1e3)), factors, t_r


def least_stable(particles: Particles, clump: Clump, factors: Factors, rayleigh_time_s: float, *,
                 tangential: bool = True, progress: bool = False) -> pd.DataFrame:
    """:func:`cluster_stability` around every whole clump of a snapshot, least stable first.

    Each clump is analysed with the whole clumps touching it (about 0.1 s a clump), so that a
    dump of the region around a blow-up, or a whole pile, says which cluster is closest to its
    time-step limit.

    Returns
    -------
    pandas.DataFrame
        ``mol, critical_dt_fraction, n_bodies, n_contacts``, sorted by ``critical_dt_fraction``.
    """
    from tqdm import tqdm

    contacts = find_contacts(particles, 0.0, "stability")  # once for every clump; checks the `mol` column
    counts = pd.Series(particles.mol).value_counts()
    whole = sorted(int(m) for m, k in counts.items() if k == clump.n_spheres)
    rows = []
    for m in tqdm(whole, disable=not progress, unit="clump", desc="ricecal stability"):
        cs = cluster_stability(particles, [m], clump, factors, rayleigh_time_s, tangential=tangential,
                               contacts=contacts)
        rows.append({"mol": m, "critical_dt_fraction": cs.critical_dt_fraction(tol=1e-3),
                     "n_bodies": len(cs.bodies), "n_contacts": len(cs.contacts)})
    return pd.DataFrame(rows, columns=["mol", "critical_dt_fraction", "n_bodies", "n_contacts"]) \
        .sort_values("critical_dt_fraction", kind="stable").reset_index(drop=True)


#: Largest stable dt_fraction against the restitution coefficient (both pairs), measured on the
#: three probed blow-ups of the paper's rig (docs/paper-comparison.md; the smallest of the three
#: at each e): clumps squeezed at the first plate impact, G 2.4 MPa.
MEASURED_CRITICAL_DT = ((0.2, 0.28), (0.25, 0.31), (0.3, 0.34), (0.4, 0.41), (0.5, 0.49), (0.6, 0.58), (0.8, 0.78))


def measured_dt_limit(restitution: float) -> float:
    """The largest stable ``dt_fraction`` measured at this restitution coefficient (interpolated in
    :data:`MEASURED_CRITICAL_DT`; held at its ends outside 0.2-0.8).

    Parameters
    ----------
    restitution : float
        The lowest coefficient of restitution of the run's pairs (rice-rice, rice-steel).

    Returns
    -------
    float
        Time step as a fraction of the Rayleigh time of the smallest sphere.
    """
    es, crit = zip(*MEASURED_CRITICAL_DT)
    return float(np.interp(restitution, es, crit))


#: Share of the measured limit that ``simulation.dt_fraction: auto`` takes.
AUTO_DT_SAFETY = 0.8


def auto_dt_fraction(restitution: float) -> float:
    """The time step ``simulation.dt_fraction: auto`` gives a run whose lowest restitution is this.

    :data:`AUTO_DT_SAFETY` of :func:`measured_dt_limit`, rounded down to 0.01 (0.32 at the Table 3
    means' 0.40, 0.24 at the screening's low 0.25).

    Parameters
    ----------
    restitution : float
        The lowest coefficient of restitution of the run's pairs (rice-rice, rice-steel, rice-plate).

    Returns
    -------
    float
        Time step as a fraction of the Rayleigh time of the smallest sphere.
    """
    return math.floor(100.0 * AUTO_DT_SAFETY * measured_dt_limit(restitution) + 1e-9) / 100.0
