"""Deck rendering: a state point becomes a LIGGGHTS input deck and its input files.

This is the 'writer' of ricecal's calculator triple (writer / launcher / reader). It
derives the physics the template needs (the clump templates, number of clumps from the fill
mass, Rayleigh time step, insertion waves, jam and settle thresholds), writes the clump files
and the rig meshes into the run directory, and renders ``templates/aor_funnel.lmp.j2``.

A sample is one clump template (``clump.txt``) or a mixture (size classes from the measured
spread, broken grains: :func:`ricecal.model.grain.grain_mixture`), one clump file and one
``fix particletemplate/multisphere`` per template. Mixture quantities are number means over
the templates (grain mass, bounding volume) or extremes (smallest sphere, largest bound).

Safety: every value that reaches the deck passes :func:`deck_value`, which accepts
only finite numbers and plain tokens. A newline, ``$``, ``&``, ``#``, a quote or white
space in a value is refused, so no value can add a command to the deck.
"""

from __future__ import annotations

import logging
import math
import re
import tempfile
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path
from typing import Any

import jinja2
import numpy as np

from ricecal import __version__
from ricecal.errors import DeckError
from ricecal.resources import resource_dir
from ricecal.model.factors import FACTOR_BY_KEY, STEEL_POISSON, STEEL_SHEAR_MODULUS_PA, Factors, youngs_modulus
from ricecal.model.design import JamSpec, SampleSpec, SimSpec
from ricecal.model.rig import RigMeshes, RigSpec, write_rig_meshes
from ricecal.model.grain import Clump, GrainTemplate, grain_mixture, number_fractions
from ricecal.model.rolling import RollingLevers, rolling_levers
from ricecal.sim.statepoint import SERIAL, StatePoint, identity, sha256_bytes

log = logging.getLogger(__name__)

TEMPLATE_DIR = resource_dir("templates")
TEMPLATE_NAME = "aor_funnel.lmp.j2"
DECK_NAME = "in.deck"
CLUMP_NAME = "clump.txt"
#: Name of the mean (or only) whole-grain template; the others are written to ``clump_<name>.txt``.
MEAN_TEMPLATE = "mean"
FUNNEL_NAME = "funnel.stl"
GATE_NAME = "gate.stl"

#: A reused fill (``simulation.reuse_fill``): the folder of the run store that holds the fills, its
#: restart file, and the shortest re-settle with the run's own frictions before the gate opens, s.
FILLS_DIR = "fills"
FILL_RESTART = "fill.restart"
FILL_STATUS = "fill_status.json"
RESETTLE_MIN_S = 0.05
#: The factors a shared fill is made at (the Table 3 means): the four frictions. Runs that differ
#: only in these share a fill.
FILL_FRICTIONS = ("friction_rr", "rolling_rr", "friction_rs", "rolling_rs")

#: Volume fraction of clump *bounding spheres* aimed for in one insertion wave.
INSERT_FRACTION = 0.2
#: Largest height of the insertion cylinder above the funnel, m.
MAX_INSERT_HEIGHT_M = 0.06
_TOKEN = re.compile(r"^[A-Za-z0-9_.+\-/]+$")


def deck_value(value: Any) -> str:
    """Format one value for the deck, refusing anything that could alter its commands.

    Parameters
    ----------
    value : int, float or str
        Numbers must be finite; strings must be plain tokens (letters, digits, ``_ . + - /``).

    Raises
    ------
    DeckError
        For booleans, None, non-finite numbers, or strings with any other character.
    """
    if isinstance(value, bool) or value is None:
        raise DeckError(f"deck value {value!r} is not a number or a plain token; this is a ricecal bug or a bad design value")
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if not math.isfinite(v):
            raise DeckError(f"deck value {value!r} is not finite; check the design's numbers")
        return repr(v)
    if isinstance(value, str) and _TOKEN.match(value) and not value.startswith("-"):
        return value
    raise DeckError(
        f"deck value {value!r} contains characters that could add a LIGGGHTS command "
        "(newline, $, &, #, quote, space...); use plain numbers and names only")


def _env() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATE_DIR)),
        undefined=jinja2.StrictUndefined,
        finalize=deck_value,
        autoescape=False,
        keep_trailing_newline=True,
    )


def _is_prime(n: int) -> bool:
    if n < 2:
        return False
    for p in range(2, int(math.isqrt(n)) + 1):
        if n % p == 0:
            return False
    return True


def _prime_run(n: int, count: int) -> list[int]:
    """``count`` primes: the first at or after ``n``, each next one at or after the last + 7920."""
    out = []
    while len(out) < count:
        if _is_prime(n):
            out.append(n)
            n += 7919
        n += 1
    return out


def liggghts_seeds(seed: int, count: int = 4) -> list[int]:
    """Distinct primes > 10000 derived from a run seed (LIGGGHTS requires prime seeds)."""
    return _prime_run(10007 + 7919 * (count * int(seed)), count)


def template_seeds(seed: int, n_templates: int) -> list[int]:
    """Distinct prime seeds of ``n_templates`` clump templates of a run.

    The first is ``liggghts_seeds(seed)[0]`` (the seed of a single template), the second the
    4th prime of :func:`liggghts_seeds` (unused otherwise), further ones the next primes on
    the same stride; none equals the distribution or insertion seed of the run.
    """
    base = liggghts_seeds(seed)
    out = [base[0], base[3]][:n_templates]
    return out + _prime_run(base[3] + 7920, n_templates - len(out))


def rayleigh_time(radius_m: float, density_kg_m3: float, shear_modulus_pa: float, poisson: float) -> float:
    """Rayleigh wave time of a sphere, s: π r sqrt(ρ/G) / (0.1631 ν + 0.8766)."""
    return math.pi * radius_m * math.sqrt(density_kg_m3 / shear_modulus_pa) / (0.1631 * poisson + 0.8766)


@dataclass(frozen=True)
class DerivedRun:
    """Quantities derived from a state point that the deck and the results need.

    All lengths in m, times in s, masses in kg unless the name says otherwise. For a mixture,
    ``grain_mass_kg`` and ``bound_volume_m3`` are number means over the templates,
    ``r_min_m`` the smallest sphere of any template and ``r_bound_m`` the largest bounding
    radius; ``clump`` is the mean whole grain's clump.

    Attributes
    ----------
    templates : tuple of GrainTemplate
        The clump templates with their mass fractions.
    number_fractions : tuple of float
        Number share of each template (sums to 1).
    """

    clump: Clump
    grain_mass_kg: float
    n_clumps: int
    r_min_m: float
    r_bound_m: float
    rayleigh_time_s: float
    dt_s: float
    check_steps: int
    ke_settle_j: float
    templates: tuple[GrainTemplate, ...]
    number_fractions: tuple[float, ...]
    bound_volume_m3: float
    rolling_levers: RollingLevers | None = None  # with contact.rolling_lever edem only

    @property
    def n_spheres_per_grain(self) -> int:
        """Spheres per clump, the same for every template."""
        return self.clump.n_spheres

    @property
    def clump_volume_error(self) -> float | None:
        """The worst (largest |.|) clump volume error over the templates, signed (negative: smaller)."""
        errors = [t.clump.volume_error for t in self.templates if t.clump.volume_error is not None]
        return max(errors, key=abs) if errors else None


@lru_cache(maxsize=32)
def mixture_for(sample: SampleSpec) -> tuple[GrainTemplate, ...]:
    """The clump templates of a sample (cached: every run of a batch shares them)."""
    return grain_mixture(sample.grain, sample.spheres_per_grain, broken_fraction=sample.broken_fraction,
                         broken_length_share=sample.broken_length_share)


def clump_for(sample: SampleSpec) -> Clump:
    """The mean whole grain's multisphere clump of a sample (the only one of a sample without a mixture)."""
    return next(t.clump for t in mixture_for(sample) if t.name == MEAN_TEMPLATE)


def template_file(name: str) -> str:
    """Clump file name of a template: ``clump.txt`` for the mean grain, ``clump_<name>.txt`` otherwise."""
    return CLUMP_NAME if name == MEAN_TEMPLATE else f"clump_{name}.txt"


@lru_cache(maxsize=32)
def _clump_files(sample: SampleSpec) -> dict[str, bytes]:
    """Clump file name -> bytes of every template of a sample, in template order."""
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for t in mixture_for(sample):
            name = template_file(t.name)
            out[name] = t.clump.write_multisphere(Path(tmp) / name).read_bytes()
    return out


def bounding_radius_m(clump: Clump) -> float:
    """Radius of the sphere about the clump's centre that holds all its spheres, m."""
    xs = np.asarray(clump.centres_mm)
    return float(np.max(np.abs(xs - xs.mean()) + np.asarray(clump.radii_mm))) * 1e-3


def _uniform_spheres(templates: tuple[GrainTemplate, ...]) -> int:
    """The spheres per clump shared by every template (the deck counts grains as spheres / n)."""
    counts = {t.clump.n_spheres for t in templates}
    if len(counts) != 1:
        raise DeckError(f"clump templates with {sorted(counts)} spheres; every template needs the same "
                        "number (sample.spheres_per_grain); this is a ricecal bug")
    return counts.pop()


def derive(sp: StatePoint) -> DerivedRun:
    """Compute the clump templates, clump count, time step and thresholds of a state point."""
    templates = mixture_for(sp.sample)
    _uniform_spheres(templates)
    rho = sp.factors.density_kg_m3
    masses = [t.clump.mass_kg(rho) for t in templates]
    fractions = number_fractions([t.mass_fraction for t in templates], masses)
    mass = sum(n * m for n, m in zip(fractions, masses))  # number mean: the mass of one grain on average
    n_clumps = max(1, int(round(sp.fill_mass_g * 1e-3 / mass)))
    r_min = min(min(t.clump.radii_mm) for t in templates) * 1e-3
    bounds = [bounding_radius_m(t.clump) for t in templates]
    bound_vol = sum(n * (4.0 / 3.0 * math.pi * rb ** 3) for n, rb in zip(fractions, bounds))
    t_r = rayleigh_time(r_min, rho, sp.factors.shear_modulus_pa, sp.factors.poisson_ratio)
    dt = float(f"{sp.simulation.dt_fraction * t_r:.3g}")
    check_steps = max(1, int(round(sp.simulation.check_interval_s / dt)))
    v = sp.simulation.settle_velocity_mm_s * 1e-3
    levers = rolling_levers([t.clump for t in templates], fractions) if sp.contact.rolling_lever == "edem" else None
    return DerivedRun(clump_for(sp.sample), mass, n_clumps, r_min, max(bounds), t_r, dt, check_steps,
                      0.5 * mass * v * v, templates, fractions, bound_vol, levers)


def _template_context(d: DerivedRun, seed: int) -> list[dict[str, Any]]:
    """One entry per clump template for the deck: seed, spheres, file, mass and number fractions, size."""
    out = []
    for t, n, s in zip(d.templates, d.number_fractions, template_seeds(seed, len(d.templates))):
        e = t.clump.ellipsoid
        out.append({"seed": s, "n_spheres": t.clump.n_spheres, "file": template_file(t.name),
                    "mass_fraction": t.mass_fraction, "name": t.name, "number_fraction": float(f"{n:.6g}"),
                    "long_axis_mm": float(f"{e.long_axis_mm:.6g}"), "short_axis_mm": float(f"{e.short_axis_mm:.6g}")})
    return out


def _context(sp: StatePoint, d: DerivedRun, sp_hash: str) -> dict[str, Any]:
    rig, f, sim, jam = sp.rig, sp.factors, sp.simulation, sp.jam
    for key, info in FACTOR_BY_KEY.items():  # defence in depth: the values were checked at load
        info.check(getattr(f, key), f"factors.{key}")
    top_r = rig.top_diameter_mm / 2e3
    funnel_top = rig.funnel_top_z_mm * 1e-3
    ins_r = top_r - d.r_bound_m - 1e-3
    if ins_r <= d.r_bound_m:
        raise DeckError(f"rig.top_diameter_mm = {rig.top_diameter_mm:g} is too small to insert grains of "
                        f"{2e3 * d.r_bound_m:.1f} mm length; make the funnel top wider")
    bound_vol = d.bound_volume_m3  # number mean of the clumps' bounding spheres
    need_h = d.n_clumps * bound_vol / (INSERT_FRACTION * math.pi * ins_r ** 2) + 2.0 * d.r_bound_m
    ins_h = min(max(need_h, 4.0 * d.r_bound_m), MAX_INSERT_HEIGHT_M)
    per_wave = max(1, int(INSERT_FRACTION * math.pi * ins_r ** 2 * (ins_h - 2 * d.r_bound_m) / bound_vol))
    n_waves = math.ceil(d.n_clumps / per_wave)
    # a wave falls clear of the region: v0 t + g t^2 / 2 = height, plus a margin
    v0 = sim.insertion_speed_m_s
    t_clear = (-v0 + math.sqrt(v0 * v0 + 2 * 9.81 * ins_h)) / 9.81
    wave_steps = max(1, int(math.ceil(1.3 * t_clear / d.dt_s)))
    per_wave = min(per_wave, d.n_clumps)
    zlo = funnel_top + 1e-3
    zhi = zlo + ins_h
    half = max(rig.plate_radius_mm * 1e-3, top_r + 0.01)
    tap_steps = max(1, int(round(jam.tap_cycles * jam.tap_period_s / d.dt_s)))
    gate_travel = rig.gate_diameter_mm * 1e-3 + rig.outlet_diameter_mm * 1e-3 + 0.01
    gate_speed = rig.gate_speed_m_s(sim.gate_opening_s)
    seeds = liggghts_seeds(sp.seed)
    check_s = d.check_steps * d.dt_s
    coh = None
    if sp.contact.cohesion:
        coh = {"model": sp.contact.cohesion, "rr": sp.contact.cohesion_energy_density_rr,
               "rs": sp.contact.cohesion_energy_density_rs}
    plate = None
    lev = d.rolling_levers  # EDEM standard rolling friction values: scaled to LIGGGHTS' lever (ricecal.model.rolling)
    if sp.contact.has_plate:
        c = sp.contact
        rolling_rp = f.rolling_rs if c.plate_rolling_friction is None else c.plate_rolling_friction
        plate = {"friction": f.friction_rs if c.plate_friction is None else c.plate_friction,
                 "rolling": rolling_rp if lev is None else lev.rice_steel(rolling_rp),
                 "restitution": f.restitution_rs if c.plate_restitution is None else c.plate_restitution}
    factors = {**f.to_dict(), "shear_modulus_pa": f.shear_modulus_pa}
    extra = []
    if lev is not None:
        factors.update(rolling_rr=lev.rice_rice(f.rolling_rr), rolling_rs=lev.rice_steel(f.rolling_rs))
        extra = [("edem_rolling_rr", f.rolling_rr), ("edem_rolling_rs", f.rolling_rs),
                 ("edem_lever_ratio_rr", float(f"{lev.pair_ratio:.6g}")),
                 ("edem_lever_ratio_rs", float(f"{lev.wall_ratio:.6g}"))]
    return {
        "template_name": TEMPLATE_NAME,
        "plate": plate,
        "ricecal_version": __version__,
        "statepoint_hash": sp_hash,
        "f": factors,
        "extra_variables": extra,
        "steel": {"youngs_modulus_pa": youngs_modulus(STEEL_SHEAR_MODULUS_PA, STEEL_POISSON),
                  "poisson_ratio": STEEL_POISSON},
        "dt_s": d.dt_s,
        "dt_fraction": sp.simulation.dt_fraction,
        "processors": [int(n) for n in sp.processors],
        "rayleigh_time_s": float(f"{d.rayleigh_time_s:.6g}"),
        "r_min_m": float(f"{d.r_min_m:.6g}"),
        "n_clumps": d.n_clumps,
        "n_spheres_per_clump": d.n_spheres_per_grain,
        "rig": {"outlet_z_m": rig.outlet_z_mm * 1e-3,
                "funnel_region_zlo_m": rig.gate_z_mm * 1e-3 - 1e-4},
        "check_steps": d.check_steps,
        "thermo_steps": d.check_steps * 5,
        "jam_checks": max(1, int(math.ceil(jam.stall_time_s / check_s))),
        "max_taps": jam.max_taps,
        "ke_settle_j": float(f"{d.ke_settle_j:.6g}"),
        "fill_checks_max": max(1, int(math.ceil(sim.max_fill_time_s / check_s))),
        "flow_checks_max": max(1, int(math.ceil(sim.max_discharge_time_s / check_s))),
        "settle_checks_max": max(1, int(math.ceil(sim.max_settle_time_s / check_s))),
        "box": {"xlo": -half, "xhi": half, "ylo": -half, "yhi": half, "zlo": -0.002, "zhi": zhi + 0.005},
        # skin = smallest sphere radius: measured on the bench rig at dt 0.5 t_R, 0.5 mm ran 11 % faster
        # than 0.28 mm (fewer neighbour-list builds) and 0.8 mm 4 % slower (longer lists)
        "neighbor_skin_m": float(f"{max(d.r_min_m, 2e-4):.4g}"),
        "cohesion": coh,
        "rolling_model": sp.contact.rolling_friction,
        "funnel_file": FUNNEL_NAME,
        "gate_file": GATE_NAME,
        "templates": _template_context(d, sp.seed),
        "seed_distribution": seeds[1],
        "seed_insert": seeds[2],
        "fill": {"radius_m": ins_r, "zlo_m": zlo, "zhi_m": zhi, "vz_m_s": -v0,
                 "per_wave": per_wave, "wave_steps": wave_steps,
                 "rate_per_s": per_wave / (wave_steps * d.dt_s),
                 "end_step": (n_waves - 1) * wave_steps + 2, "n_waves": n_waves},
        "gate": {"speed_m_s": gate_speed, "steps": max(1, int(math.ceil(gate_travel / gate_speed / d.dt_s)))},
        "tap": {"amplitude_x_m": jam.tap_amplitude_mm * 1e-3, "amplitude_z_m": jam.tap_amplitude_mm * 1e-3,
                "period_s": jam.tap_period_s, "steps": tap_steps},
        "write_vtk": sim.write_vtk,
        "mode": "full",
        "reuse": None,
        "probe": None if sim.probe is None else {
            "from_step": sim.probe.from_step, "to_step": sim.probe.to_step, "every": sim.probe.every,
            "region": None if sim.probe.centre_mm is None else  # x y z r, m
            [c * 1e-3 for c in (*sim.probe.centre_mm, sim.probe.radius_mm)]},
    }


_HASH_PLACEHOLDER = "0" * 16


@dataclass(frozen=True)
class PreparedRun:
    """A state point made concrete: identity, derived quantities and rendered deck text.

    ``files`` maps file names in the run directory to their bytes (deck, clump, meshes).
    ``fill`` is the shared fill the run starts from (``simulation.reuse_fill``), itself prepared:
    it lives in ``<output>/fills/<fill hash>/`` and is run once, before the first run that needs it.
    """

    statepoint: StatePoint
    hash: str
    identity: dict[str, Any]
    derived: DerivedRun
    files: dict[str, bytes]
    fill: "PreparedRun | None" = None


def fill_statepoint(sp: StatePoint) -> StatePoint:
    """The state point of the settled fill a ``reuse_fill`` run starts from.

    The run's own grain, clump, rig, fill mass, density, modulus, Poisson ratio, restitutions,
    contact model, time step and seed; the four frictions at the Table 3 means (the run switches to
    its own before the gate opens); serial, with the default jam settings and stage limits (the fill
    uses neither), no probe. Runs that differ only in frictions or jam settings share it.
    """
    means = Factors()
    factors = replace(sp.factors, **{k: getattr(means, k) for k in FILL_FRICTIONS})
    sim_default = SimSpec()
    sim = replace(sp.simulation, probe=None, write_vtk=False, reuse_fill=False,
                  max_discharge_time_s=sim_default.max_discharge_time_s,
                  max_settle_time_s=sim_default.max_settle_time_s)
    return replace(sp, factors=factors, simulation=sim, jam=JamSpec(), processors=SERIAL)


@lru_cache(maxsize=32)
def _meshes(rig: RigSpec, mesh_dir: Path) -> RigMeshes:
    return write_rig_meshes(rig, mesh_dir)


#: The tag (in the template) that ends a deck line which only writes a file (``write_dump``: it does
#: not touch the atoms). Such lines are left out of the deck's fingerprint, so adding one keeps
#: every identity.
OUTPUT_ONLY = "# output only: not part of the run's identity"


def physics_text(deck: str) -> str:
    """The deck without its output-only lines (:data:`OUTPUT_ONLY`): what the fingerprint hashes."""
    return "\n".join(ln for ln in deck.split("\n") if not ln.rstrip().endswith(OUTPUT_ONLY))


def prepare(sp: StatePoint, mesh_dir: Path, template: str = TEMPLATE_NAME,
            extra_context: dict[str, Any] | None = None, *, mode: str | None = None) -> PreparedRun:
    """Derive, fingerprint and render one state point (writes meshes into ``mesh_dir``).

    Parameters
    ----------
    sp : StatePoint
        The run.
    mesh_dir : Path
        Folder for the rig STL files (shared by runs with the same rig).
    template : str
        Template in ``templates/``; the default is the angle-of-repose deck. Others
        (``bench_naive.lmp.j2``) extend it, and their context goes in ``extra_context``,
        which is part of the run's identity.
    mode : {None, "fill"}
        ``"fill"``: the deck of a shared fill (stops at the closed gate and writes a restart). None:
        the run's own deck; with ``simulation.reuse_fill`` it starts from its fill (prepared too).
    """
    fill = None
    if mode is None and sp.simulation.reuse_fill and template == TEMPLATE_NAME:
        fill = prepare(fill_statepoint(sp), mesh_dir, mode="fill")
    d = derive(sp)
    meshes = _meshes(sp.rig, Path(mesh_dir))
    clump_files = _clump_files(sp.sample)
    env = _env()
    # The template file itself is not an input: the rendered deck (below) is, so a template
    # edit that leaves the deck as it was (a Jinja comment, an option branch not taken) keeps
    # every finished run valid, and any edit that changes the deck gives new identities.
    fingerprints = {
        "funnel": meshes.funnel_sha256,
        "gate": meshes.gate_sha256,
        **{Path(name).stem: sha256_bytes(data) for name, data in clump_files.items()},  # clump, clump_small...
    }
    sp_doc = sp.to_dict()
    if mode == "fill":
        sp_doc["stage"] = "fill"
    if fill is not None:
        fingerprints["fill"] = fill.hash
    if template != TEMPLATE_NAME or extra_context:
        sp_doc["deck"] = {"template": template, "context": dict(extra_context or {})}
    # The rendered deck itself is an input: any change to how ricecal derives or renders a
    # value (not only to the template file) gives a new identity. It is hashed with a
    # placeholder where the deck names its own state-point hash, and without the lines that only
    # write a file (OUTPUT_ONLY).
    tpl = env.get_template(template)
    ctx = {**_context(sp, d, _HASH_PLACEHOLDER), **(extra_context or {})}
    if mode == "fill":
        ctx["mode"] = "fill"
    elif fill is not None:
        check_s = d.check_steps * d.dt_s
        ctx["mode"] = "continue"
        ctx["reuse"] = {"hash": fill.hash, "restart": f"../{FILLS_DIR}/{fill.hash}/{FILL_RESTART}",
                        "resettle_checks_min": max(1, int(math.ceil(RESETTLE_MIN_S / check_s)))}
    draft = tpl.render(**ctx)
    fingerprints["deck"] = sha256_bytes(physics_text(draft).encode("ascii"))
    doc, sp_hash = identity(sp_doc, fingerprints)
    deck = draft.replace(_HASH_PLACEHOLDER, sp_hash)
    files = {
        DECK_NAME: deck.encode("ascii"),
        **clump_files,
        FUNNEL_NAME: Path(meshes.funnel_path).read_bytes(),
        GATE_NAME: Path(meshes.gate_path).read_bytes(),
    }
    log.debug("prepared %s: %d clumps, dt %.3g s", sp_hash, d.n_clumps, d.dt_s)
    return PreparedRun(sp, sp_hash, doc, d, files, fill)
