"""The catalogue of candidate physics that ``ricecal diagnose`` can add to the base model.

Each :class:`Candidate` is a real deck option with one parameter and a physical story
for rice. Its *base value* is what the base model implies (no cohesion, the plate as the
funnel's steel, the mean grain, whole grains, the design's clump); :meth:`Candidate.apply`
gives the design with the parameter set, so the normal runner simulates it.

========================  ======================================  =====================
name                      parameter (unit)                        deck option
========================  ======================================  =====================
``cohesion``              cohesion energy density (J/m^3)         ``contact.cohesion: sjkr``
``plate_friction``        rice-plate sliding friction (-)         ``contact.plate_friction``
``wall_friction``         rice-steel friction of the funnel (-)   ``factors.friction_rs`` + plate kept
``polydispersity``        size spread sd / mean of L, B, T (-)    ``sample.grain.*_sd_mm``
``broken_grains``         mass fraction of broken grains (-)      ``sample.broken_fraction``
``finer_clump``           share of the way to the finer clump     ``sample.spheres_per_grain``
========================  ======================================  =====================

Cohesion ranges from none to the pull of the strongest water bridge at the contacts of a resting
pile (:func:`water_bridge_cohesion`, from the design's grain, density and stiffness): surface
moisture cannot hold grains harder than that.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Callable

from ricecal.model.design import Design
from ricecal.errors import ConfigError
from ricecal.measure.discharge import G_M_S2
from ricecal.model.grain import grain_mixture
from ricecal.sim.stability import ContactMaterials

#: Surface tension of water at 20 C, N/m: the strongest liquid bridge surface moisture can form.
WATER_SURFACE_TENSION_N_M = 0.0728


@dataclass(frozen=True)
class Candidate:
    """One candidate physics term.

    Parameters
    ----------
    name : str
        Catalogue name (the ``diagnose.candidates`` key).
    parameter : str
        What the parameter is, in words.
    unit : str
        Its unit ("" for a share or a coefficient).
    story : str
        Why rice might show it.
    base : callable
        Design -> the parameter value the base model implies.
    bounds : callable
        Design -> (lowest, highest) physical value.
    probe : callable
        Design -> the default value at which the signature is simulated.
    setter : callable
        (Design, value) -> the design with the parameter set.
    discrete : bool
        True if only the base and the probe value can be simulated (e.g. a sphere count).
    """

    name: str
    parameter: str
    unit: str
    story: str
    base: Callable[[Design], float]
    bounds: Callable[[Design], tuple[float, float]]
    probe: Callable[[Design], float]
    setter: Callable[[Design, float], Design]
    discrete: bool = False

    def apply(self, design: Design, value: float) -> Design:
        """The design with this candidate's parameter at ``value`` (checked against its bounds)."""
        lo, hi = self.bounds(design)
        if not lo - 1e-12 <= value <= hi + 1e-12:
            raise ConfigError(f"diagnose.candidates.{self.name}", f"{self.parameter} {value:g} {self.unit} lies "
                              f"outside [{lo:g}, {hi:g}]".rstrip(), design.source)
        return self.setter(design, float(value))

    def describe(self, value: float) -> str:
        """The parameter and value in words, e.g. 'cohesion energy density 4000 J/m^3'."""
        if self.name == "finer_clump":
            return f"{self.parameter} {value:.2f}"
        return f"{self.parameter} {value:.3g}{(' ' + self.unit) if self.unit else ''}"


@lru_cache(maxsize=32)
def _largest_sphere_and_volume(grain, spheres: int) -> tuple[float, float]:
    """The mean grain's clump: its largest sphere radius, mm, and its volume, mm^3."""
    clump = grain_mixture(grain, spheres)[0].clump
    return max(clump.radii_mm), clump.volume_mm3


def water_bridge_cohesion(d: Design) -> float:
    """The cohesion energy density at which sjkr's pull equals the strongest water bridge, J/m^3.

    A liquid bridge between two spheres of radius r pulls at most 2 pi r gamma (zero contact angle,
    gamma the surface tension of water). LIGGGHTS' sjkr pulls with k times the area of the circle
    where the spheres overlap, pi r delta for an overlap delta << r. Between the clump's largest
    spheres pressed by one grain's weight (Hertz: delta = (3 m g / (4 E* sqrt(r / 2)))^(2/3),
    E* = E / (2 (1 - nu^2))), the two are equal at k = 2 gamma / delta. A stronger k pulls harder
    than any film of water can at the contacts that hold a pile and a funnel's arch together; it
    is the top of the cohesion candidate's range (~100 kJ/m^3 for the bench rig's HWR at the
    Table 3 means and the lab's kernel mass).
    """
    f = d.factors
    r_mm, volume_mm3 = _largest_sphere_and_volume(d.sample.grain, d.sample.spheres_per_grain)
    r = r_mm * 1e-3
    weight = f.density_kg_m3 * volume_mm3 * 1e-9 * G_M_S2
    e_star = ContactMaterials.from_factors(f).effective(wall=False)[0]  # Y* of a rice-rice contact
    delta = (3.0 * weight / (4.0 * e_star * math.sqrt(r / 2.0))) ** (2.0 / 3.0)
    return float(f"{2.0 * WATER_SURFACE_TENSION_N_M / delta:.3g}")


def _cohesion(d: Design, v: float) -> Design:
    if v <= 0:
        return replace(d, contact=replace(d.contact, cohesion=None, cohesion_energy_density_rr=0.0,
                                          cohesion_energy_density_rs=0.0))
    return replace(d, contact=replace(d.contact, cohesion="sjkr", cohesion_energy_density_rr=round(v, 3),
                                      cohesion_energy_density_rs=round(v, 3)))


def _plate(d: Design, v: float) -> Design:
    same = abs(v - d.factors.friction_rs) < 1e-12
    return replace(d, contact=replace(d.contact, plate_friction=None if same else round(v, 6)))


def _wall(d: Design, v: float) -> Design:
    """Funnel and gate steel at friction ``v``; the plate keeps its own (or the base steel) value."""
    if abs(v - d.factors.friction_rs) < 1e-12:
        return d
    plate = d.contact.plate_friction if d.contact.plate_friction is not None else d.factors.friction_rs
    f = replace(d.factors, friction_rs=round(v, 6))
    return replace(d, factors=f, runs=tuple(f if r == d.factors else r for r in d.runs),
                   contact=replace(d.contact, plate_friction=plate))


def _spread(d: Design, v: float) -> Design:
    g = d.sample.grain
    sds = [None if v <= 0 else round(v * m, 6) for m in (g.length_mm, g.width_mm, g.thickness_mm)]
    grain = replace(g, length_sd_mm=sds[0], width_sd_mm=sds[1], thickness_sd_mm=sds[2])
    return replace(d, sample=replace(d.sample, grain=grain))


def _broken(d: Design, v: float) -> Design:
    return replace(d, sample=replace(d.sample, broken_fraction=round(v, 6)))


#: Spheres of the finer clump, by spheres of the base clump (the paper's 9 and 7).
FINER = {7: 11, 9: 13}


def _finer_n(d: Design) -> int:
    n = d.sample.spheres_per_grain
    return FINER.get(n, n + 4)


def _finer(d: Design, v: float) -> Design:
    n0 = d.sample.spheres_per_grain
    n = int(round(n0 + v * (_finer_n(d) - n0)))
    return replace(d, sample=replace(d.sample, spheres_per_grain=n))


CATALOGUE: dict[str, Candidate] = {c.name: c for c in (
    Candidate("cohesion", "cohesion energy density", "J/m^3",
              "surface moisture left by water-mist polishing forms liquid bridges between grains and to the "
              "steel (LIGGGHTS sjkr: a force energy density x contact area)",
              base=lambda d: 0.0, bounds=lambda d: (0.0, water_bridge_cohesion(d)), probe=lambda d: 5000.0,
              setter=_cohesion),
    Candidate("plate_friction", "rice-plate friction", "",
              "the plate's finish is not the funnel's steel (polished, dusty, a film of bran): the pile's foot "
              "slides and spreads differently",
              base=lambda d: d.factors.friction_rs, bounds=lambda d: (0.05, 1.0),
              probe=lambda d: max(0.05, d.factors.friction_rs - 0.3), setter=_plate),
    Candidate("wall_friction", "rice-steel friction of the funnel wall", "",
              "the funnel's steel is rougher (or worn, or dusty) than the plate's: friction at the wall holds "
              "the grains back and slows the discharge while the pile on the plate is unchanged",
              base=lambda d: d.factors.friction_rs, bounds=lambda d: (0.05, 1.0),
              probe=lambda d: min(1.0, d.factors.friction_rs + 0.3), setter=_wall),
    Candidate("polydispersity", "size spread (sd / mean of L, B and T)", "",
              "real kernels are not all the mean grain: small ones fill the voids between large ones and large "
              "ones roll further (3 size classes, Gauss-Hermite weights)",
              base=lambda d: 0.0, bounds=lambda d: (0.0, 0.25), probe=lambda d: 0.15, setter=_spread),
    Candidate("broken_grains", "mass fraction of broken grains", "",
              "milling and polishing break kernels; the halves are rounder, pack tighter and roll more",
              base=lambda d: 0.0, bounds=lambda d: (0.0, 0.6), probe=lambda d: 0.4, setter=_broken),
    Candidate("finer_clump", "share of the way to the finer clump", "",
              "a clump of few spheres has bumps a smooth kernel does not: artificial interlocking that a finer "
              "clump (13 spheres for 9, 11 for 7) removes",
              base=lambda d: 0.0, bounds=lambda d: (0.0, 1.0), probe=lambda d: 1.0, setter=_finer, discrete=True),
)}
