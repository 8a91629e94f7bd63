"""``ricecal export``: a calibrated material as a LIGGGHTS user takes it into a machine simulation.

From a design (its base factors) or from the verification of its finished campaign (the chosen
point), it writes into a folder:

* ``<name>.lmp``: an include file that sets the material properties of rice and steel, the
  contact and rolling model, the clump template and its distribution, and the time step, with the
  units and where every value came from in comments (template ``templates/material.lmp.j2``);
* ``<name>-clump.txt``: the clump's spheres (x y z r, m), as the include file reads it;
* ``<name>.json``: the same values as data.
"""

from __future__ import annotations

import json
import logging
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import jinja2

from ricecal import __version__
from ricecal.errors import InputError
from ricecal.calibrate.spec import campaign_dir
from ricecal.calibrate.rerun import write_verify_design
from ricecal.calibrate.verdict import interval_words
from ricecal.fileio import atomic_write, jsonable
from ricecal.model.design import Design
from ricecal.model.numbers import canonical_number
from ricecal.model.factors import (FACTOR_BY_SYMBOL, FACTOR_TABLE, STEEL_POISSON, STEEL_SHEAR_MODULUS_PA, Factors,
                                   youngs_modulus)
from ricecal.sim.deck import TEMPLATE_DIR, derive, liggghts_seeds, mixture_for
from ricecal.sim.statepoint import statepoints

log = logging.getLogger(__name__)

EXPORT_TEMPLATE = "material.lmp.j2"
#: Where a finished campaign keeps its verification (the calibrated point).
VERIFICATION_JSON = "verification.json"


@dataclass(frozen=True)
class Export:
    """The files written and the material they hold."""

    include: Path
    clump: Path
    json: Path
    doc: dict[str, Any]
    #: ``<label>-verify.yaml``, a design rerunning one verification seed (from a campaign only).
    verify: Path | None = None


#: The campaign's chosen point: which factors it solved for and chose (beside the verification).
TARGET_JSON = "target.json"


def factor_origins(factors: Factors, calibrated: dict[str, str] | None = None,
                   other: str = "the design's value") -> dict[str, str]:
    """Where each of the nine factors' values came from, in words, for the include file and JSON.

    Parameters
    ----------
    factors : Factors
        The exported factors.
    calibrated : dict, optional
        Factor key -> how a campaign set it (the factors of its chosen point); given, the other
        factors are the ones the campaign held.
    other : str
        Where a value off its Table 3 mean came from, without ``calibrated``.

    Examples
    --------
    >>> from ricecal.model.factors import Factors
    >>> o = factor_origins(Factors.from_mapping({"friction_rr": 0.61}), {"rolling_rr": "calibrated"})
    >>> o["rolling_rr"], o["friction_rr"], o["friction_rs"]
    ('calibrated', "held at the design's value", 'held at the Table 3 mean')
    >>> factor_origins(Factors.from_mapping({}))["friction_rs"]
    'the Table 3 mean'
    """
    held = "held at " if calibrated else ""
    out = {}
    for f in FACTOR_TABLE:
        if f.key in (calibrated or {}):
            out[f.key] = calibrated[f.key]
        elif math.isclose(getattr(factors, f.key), f.mean, rel_tol=1e-9):
            out[f.key] = held + "the Table 3 mean"
        else:
            out[f.key] = "held at the design's value" if calibrated else other
    return out


def _campaign_origins(target: dict) -> dict[str, str]:
    """Factor key -> how the campaign's chosen point set it (``target.json``: solved for, or chosen)."""
    natural = target.get("natural") or {}
    solved = FACTOR_BY_SYMBOL[target["solved_for"]].key if target.get("solved_for") in FACTOR_BY_SYMBOL else None
    rule = target.get("rule")
    return {k: ("calibrated: solved for the target AOR on the response surface" if k == solved else
                "calibrated: chosen on the target curve" + (f", {rule}" if rule else ""))
            for k in natural}


def calibrated_factors(design: Design, records: str | Path | None = None) -> tuple[Factors, str]:
    """The factors of a finished campaign's verification, and a line saying where they came from.

    Where the verification missed (or could not settle its interval) and a refinement round ran
    (``campaign.verification.refine``),
    the factors of its last round: the point a user takes.

    Parameters
    ----------
    design : Design
        The campaign's design.
    records : str or Path, optional
        A folder holding the campaign's ``verification.json`` (e.g. the committed
        ``docs/calibration/<rice>/``); default the design's own ``<output>/<campaign.folder>/``.

    Raises
    ------
    InputError
        If the campaign has no finished verification yet.
    """
    path = Path(records or campaign_dir(design)) / VERIFICATION_JSON
    refined = _refinement(path.parent)
    if refined:
        f, line = _verified(refined)
        after = ("missed" if refined.get("because", "missed") == "missed" else
                 "left its interval across an edge of the 3 % criterion")
        return f, (f"Refined by ricecal's campaign ({refined['refined_rounds']} round(s) after the verification "
                   f"{after}: the verification runs joined the quadratic fit and the target was solved again). "
                   + line.replace("Calibrated by ricecal's campaign: verification", "Verification")
                   + _interval_line(path.parent))
    how = (f"`ricecal run {design.source}` to the end" if not records else
           f"`ricecal run {design.source}` to the end and `ricecal report {design.source} --out {records}`")
    try:
        ver = json.loads(path.read_text())
    except (OSError, ValueError):
        raise InputError(f"{path}: no verification of this design's campaign yet; run {how}, or export the "
                         "design's own factors without --from-campaign") from None
    if ver.get("stopped") or "point" not in ver:
        left = f" ({ver['not_run']} of its runs not made yet)" if ver.get("not_run") else ""
        raise InputError(f"{path}: the verification is not finished{left}; run {how}")
    f, line = _verified(ver)
    return f, line + _interval_line(path.parent)


def _interval_line(folder: Path) -> str:
    """The sentence on the solved factor's calibration interval (``target.json``), or ''."""
    try:
        iv = json.loads((folder / TARGET_JSON).read_text()).get("interval")
    except (OSError, ValueError):
        return ""
    return (f" Calibration interval from the CCD, where its surface still holds the target: {interval_words(iv)}."
            if iv else "")


#: A campaign's refinement rounds after a missed verification (``campaign.verification.refine``).
REFINEMENT_JSON = "refinement.json"


def _refinement(folder: Path) -> dict:
    """The finished refinement beside the verification with at least one round run, else {}."""
    try:
        ref = json.loads((folder / REFINEMENT_JSON).read_text())
    except (OSError, ValueError):
        return {}
    return ref if not ref.get("stopped") and "point" in ref and ref.get("refined_rounds") else {}


def _verified(ver: dict) -> tuple[Factors, str]:
    """The factors of a verification's point and the line saying how they were verified."""
    f = Factors.from_mapping({k: v for k, v in ver["point"].items() if k in {i.key for i in FACTOR_TABLE}})
    aor = ", ".join(f"{a:.2f}" for a in ver.get("aor_deg", []))
    line = (f"Calibrated by ricecal's campaign: verification AOR {aor} deg (mean {ver.get('mean_aor_deg', 0):.2f}, "
            f"relative error of the mean {ver.get('rel_error_of_mean_pct', 0):.2f} %) at seeds {ver.get('seeds')}.")
    verdict = (ver.get("verdict") or {}).get("sentence")
    if verdict:
        line += f" 3 % criterion on the mean: {verdict}."
    return f, line


def campaign_origins(design: Design, records: str | Path | None = None) -> dict[str, str]:
    """Factor key -> how a finished campaign set it (its ``target.json`` beside the verification;
    empty where there is none, e.g. records written before it was kept)."""
    path = Path(records or campaign_dir(design)) / TARGET_JSON
    try:
        target = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    refined = _refinement(path.parent)
    if refined.get("chosen"):
        ch = refined["chosen"]
        target = {**target, "natural": ch["natural"], "rule": ch.get("rule"),
                  "solved_for": ch.get("solved_for") or target.get("solved_for")}
        return {k: v + " (refined with the verification runs in the fit)" for k, v in _campaign_origins(target).items()}
    return _campaign_origins(target)


def export_material(design: Design, out_dir: str | Path, *, from_campaign: bool | str | Path = False,
                    name: str | None = None) -> Export:
    """Write the include file, clump file and JSON of the design's material into ``out_dir``.

    Parameters
    ----------
    design : Design
        A single-grain design (a mixture of clump templates is not exported).
    out_dir : str or Path
        Folder for the files (made if missing).
    from_campaign : bool or str or Path
        Take the factors of the campaign's verification instead of the design's ``factors:``:
        ``True`` from the run store (``<output>/<campaign.folder>/verification.json``), a folder from its
        ``verification.json`` (the committed records, ``docs/calibration/<rice>/``).
    name : str, optional
        File stem (default ``<sample label>-<design name>``).
    """
    sp = statepoints(design)[0]
    records = None
    if from_campaign:
        records = None if from_campaign is True else from_campaign
        factors, provenance = calibrated_factors(design, records)
        sp = replace(sp, factors=factors)
        origins = factor_origins(factors, campaign_origins(design, records), "the campaign's verified point")
    else:
        provenance = "The factors of the design's `factors:` section (others at the Table 3 means)."
        origins = factor_origins(sp.factors)
    templates = mixture_for(sp.sample)
    if len(templates) > 1:
        raise InputError(f"{design.source}: sample has {len(templates)} clump templates (size classes or broken "
                         "grains); export a design with one mean grain")
    d = derive(sp)
    stem = name or f"{design.sample.label}-{design.name}"
    out = Path(out_dir)
    include, clump, js = out / f"{stem}.lmp", out / f"{stem}-clump.txt", out / f"{stem}.json"
    f = sp.factors
    lev = d.rolling_levers
    rolling = {"rr": f.rolling_rr, "rs": f.rolling_rs} if lev is None else \
        {"rr": lev.rice_rice(f.rolling_rr), "rs": lev.rice_steel(f.rolling_rs)}
    fac = {**f.to_dict(), "rolling_rr": rolling["rr"], "rolling_rs": rolling["rs"],
           "shear_modulus_pa": f.shear_modulus_pa}
    c = sp.contact
    cohesion = None if not c.cohesion else {"model": c.cohesion, "rr": c.cohesion_energy_density_rr,
                                             "rs": c.cohesion_energy_density_rs}
    seeds = liggghts_seeds(sp.seed)
    ctx = {
        "label": design.sample.label, "ricecal_version": __version__,
        "source": Path(design.source).name if design.source else design.name, "provenance": provenance,
        "include_name": include.name, "clump_name": clump.name, "rolling_model": c.rolling_friction,
        "cohesion": cohesion, "f": fac, "origin": origins,
        "levers": None if lev is None else {"edem_rr": f.rolling_rr, "edem_rs": f.rolling_rs,
                                            "ratio_rr": f"{lev.pair_ratio:.4g}", "ratio_rs": f"{lev.wall_ratio:.4g}"},
        "steel": {"youngs_modulus_pa": youngs_modulus(STEEL_SHEAR_MODULUS_PA, STEEL_POISSON),
                  "poisson_ratio": STEEL_POISSON},
        "n_spheres": d.n_spheres_per_grain,
        "grain": {"length_mm": sp.sample.grain.length_mm, "width_mm": sp.sample.grain.width_mm,
                  "thickness_mm": sp.sample.grain.thickness_mm,
                  "short_axis_mm": float(f"{sp.sample.grain.short_axis_mm:.4g}")},
        "grain_mass_mg": f"{d.grain_mass_kg * 1e6:.4g}",
        "seed_template": seeds[0], "seed_distribution": seeds[1],
        "dt_fraction": sp.simulation.dt_fraction, "r_min_m": f"{d.r_min_m:.6g}",
        "rayleigh_time_s": f"{d.rayleigh_time_s:.6g}", "dt_s": d.dt_s,
    }
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATE_DIR)), undefined=jinja2.StrictUndefined,
                             autoescape=False, keep_trailing_newline=True,  # a user's file: comments in words
                             finalize=lambda v: f"{v:.12g}" if isinstance(v, float) else v)
    text = env.get_template(EXPORT_TEMPLATE).render(**ctx)
    out.mkdir(parents=True, exist_ok=True)
    templates[0].clump.write_multisphere(clump)
    atomic_write(include, text)
    doc = {"label": design.sample.label, "provenance": provenance, "source": ctx["source"],
           "ricecal_version": __version__, "units": "SI (m, kg, s, Pa)",
           "factors": {k: canonical_number(v) for k, v in f.to_dict().items()}, "factor_origin": origins,
           "liggghts_rolling": {k: canonical_number(v) for k, v in rolling.items()}, "rolling_model": c.rolling_friction,
           "rolling_lever": c.rolling_lever, "cohesion": cohesion,
           "youngs_modulus_rice_pa": youngs_modulus(f.shear_modulus_pa, f.poisson_ratio),
           "steel": ctx["steel"], "grain_mm": ctx["grain"], "grain_mass_kg": d.grain_mass_kg,
           "clump": {"file": clump.name, "n_spheres": d.n_spheres_per_grain,
                     "centres_mm": templates[0].clump.centres_xyz_mm.tolist(),
                     "radii_mm": list(templates[0].clump.radii_mm)},
           "time_step": {"dt_s": d.dt_s, "dt_fraction": sp.simulation.dt_fraction,
                         "rayleigh_time_s": d.rayleigh_time_s, "r_min_m": d.r_min_m}}
    atomic_write(js, json.dumps(jsonable(doc), indent=2) + "\n")
    verify = None
    if from_campaign:
        ver = verification_record(Path(records or campaign_dir(design)))
        verify = write_verify_design(design, factors, ver["seeds"], ver.get("aor_deg", []), out,
                                     _recorded_hashes(Path(records or campaign_dir(design)), ver))
    log.info("exported %s to %s", design.sample.label, out)
    return Export(include, clump, js, doc, verify)


def verification_record(folder: Path) -> dict:
    """The verification a user takes from a campaign folder: its last refinement round where one
    ran (:data:`REFINEMENT_JSON`), else :data:`VERIFICATION_JSON` (its point, seeds and AORs)."""
    refined = _refinement(folder)
    return refined or json.loads((folder / VERIFICATION_JSON).read_text())


def _recorded_hashes(folder: Path, ver: dict) -> dict[int, str]:
    """Seed -> state-point hash of the verification's runs (its ``*_runs.csv``), where recorded."""
    import pandas as pd  # only here

    stage = "refinement" if ver.get("refined_rounds") else "verification"
    try:
        runs = pd.read_csv(folder / f"{stage}_runs.csv")
    except (OSError, ValueError):
        return {}
    if ver.get("refined_rounds") and "round" in runs:
        runs = runs[runs["round"] == runs["round"].max()]
    return {int(s): str(h) for s, h in zip(runs["seed"], runs["statepoint_hash"])}


