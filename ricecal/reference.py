"""The design-file reference and its JSON Schema, generated from what the validators check.

:func:`trace_design_keys` loads a design that uses every section (the shipped ``ci.yaml`` with a
probe, synth and diagnose sections added) under :func:`ricecal.model.keys.tracing`, with the
validators told to check the branches that design does not take (both ways of giving the grain).
Every key's type, default and allowed range is what its validator noted; only the sentence
saying what a key means comes from :data:`MEANING`. ``ricecal reference`` writes
``docs/reference.md`` and ``docs/design.schema.json``; a test regenerates both and fails if the
committed files differ, if a key has no meaning, or if a meaning names a key no validator checks.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import yaml

from ricecal.calibrate.spec import parse_campaign
from ricecal.diagnose.spec import parse_diagnose
from ricecal.diagnose.synth import parse_synth
from ricecal.model import design as _design
from ricecal.model.keys import REQUIRED, KeyInfo, Trace, tracing
from ricecal.resources import resource_dir

#: Section order of the reference, with a line on each.
SECTIONS = {
    "": "Top level",
    "sample": "The grain and its clump",
    "rig": "The funnel rig (the paper's by default)",
    "factors": "The nine factors of the paper's Table 3 (rr rice-rice, rs rice-steel)",
    "contact": "Contact model",
    "simulation": "Numerics (part of a run's identity)",
    "jam": "Jam detection and taps",
    "post": "Post-processing (not part of a run's identity)",
    "campaign": "The calibration chain or adaptive search (`ricecal run`)",
    "synth": "How `ricecal synth` makes a recording from the design's runs",
    "diagnose": "How `ricecal diagnose` calibrates and attributes",
}

#: Units by key-name ending (longest first).
UNITS = (("_kg_m3", "kg/m³"), ("_mm_s", "mm/s"), ("_m_s", "m/s"), ("_mpa", "MPa"), ("_deg", "deg"),
         ("_mm", "mm"), ("_g_s", "g/s"), ("_g", "g"), ("_s", "s"), ("_px", "px"), ("_pct", "%"))
UNIT_OF = {"contact.cohesion_energy_density_rr": "J/m³", "contact.cohesion_energy_density_rs": "J/m³",
           "simulation.dt_fraction": "Rayleigh times", "synth.mm_per_px": "mm/px", "synth.noise_sigma": "grey levels"}

#: What each key means (one sentence); type, unit, default and range come from the validators.
MEANING = {
    "name": "Name of the design (runs, reports).",
    "output": "Folder of the run store: one sub-folder per state-point hash.",
    "sample": "The grain sample.",
    "sample.label": "Sample name, e.g. HWR.",
    "sample.grain": "Mean grain size (or give `sample.grains_csv`).",
    "sample.grain.length_mm": "Mean grain length L.",
    "sample.grain.width_mm": "Mean grain width B.",
    "sample.grain.thickness_mm": "Mean grain thickness T.",
    "sample.grain.length_sd_mm": "Standard deviation of L; any sd > 0 makes three size classes.",
    "sample.grain.width_sd_mm": "Standard deviation of B.",
    "sample.grain.thickness_sd_mm": "Standard deviation of T.",
    "sample.grains_csv": "Measured grains instead of `sample.grain`; their means are used.",
    "sample.size_classes_from_csv": "Also use the CSV's spread (three size classes).",
    "sample.spheres_per_grain": "Spheres of the multisphere clump (paper: 9 HWR, 7 DWR).",
    "sample.broken_fraction": "Mass fraction of broken grains.",
    "sample.broken_length_share": "Length of a broken piece as a share of L.",
    "fill_mass_g": "Mass poured into the funnel; sets the number of clumps.",
    "rig": "The funnel, gate and plate.",
    "rig.outlet_diameter_mm": "Inner diameter of the tube and outlet (paper: 15).",
    "rig.tube_length_mm": "Length of the straight tube below the cone (paper: 50).",
    "rig.outlet_height_mm": "Height of the outlet rim above the plate (paper: 50).",
    "rig.cone_half_angle_deg": "Half angle of the cone, from the axis.",
    "rig.top_diameter_mm": "Diameter of the cone's top.",
    "rig.plate_radius_mm": "Radius of the plate; grains beyond it are off the plate.",
    "rig.plate": "Plate material.",
    "rig.n_segments": "Facets around the funnel's circumference in the STL mesh.",
    "factors": "Held values of the nine factors (default the Table 3 means).",
    "factors.poisson_ratio": "X1 Poisson's ratio of rice.",
    "factors.density_kg_m3": "X2 density of rice.",
    "factors.shear_modulus_mpa": "X3 shear modulus of rice.",
    "factors.restitution_rr": "X4 restitution, rice-rice.",
    "factors.friction_rr": "X5 static friction, rice-rice.",
    "factors.rolling_rr": "X6 rolling friction, rice-rice.",
    "factors.restitution_rs": "X7 restitution, rice-steel.",
    "factors.friction_rs": "X8 static friction, rice-steel.",
    "factors.rolling_rs": "X9 rolling friction, rice-steel.",
    "runs": "Several runs, each overriding some factors (names or X1..X9).",
    "seeds": "Random seeds; every run is simulated once per seed.",
    "contact": "Contact model options.",
    "contact.rolling_friction": "LIGGGHTS rolling-friction model (cdt is closest to EDEM's).",
    "contact.rolling_lever": "edem: read the rolling coefficients as EDEM's (multiplied by the clump's lever ratio).",
    "contact.cohesion": "Cohesion model for moist grains (simplified JKR).",
    "contact.cohesion_energy_density_rr": "Cohesion energy density, rice-rice.",
    "contact.cohesion_energy_density_rs": "Cohesion energy density, rice-steel.",
    "contact.plate_friction": "Rice-plate static friction when the plate differs from the funnel's steel.",
    "contact.plate_rolling_friction": "Rice-plate rolling friction.",
    "contact.plate_restitution": "Rice-plate restitution.",
    "simulation": "Numerical settings.",
    "simulation.dt_fraction": "Time step as a fraction of the smallest sphere's Rayleigh time.",
    "simulation.settle_velocity_mm_s": "Settled when the kinetic energy per grain is below a grain at this speed.",
    "simulation.check_interval_s": "Simulated time between settle and jam checks.",
    "simulation.max_fill_time_s": "Longest fill stage.",
    "simulation.max_discharge_time_s": "Longest discharge stage.",
    "simulation.max_settle_time_s": "Longest settle stage.",
    "simulation.insertion_speed_m_s": "Downward speed of inserted grains.",
    "simulation.write_vtk": "Also write final.vtu for ParaView.",
    "simulation.reuse_fill": "Start each run from a shared settled fill (made at the Table 3 mean frictions).",
    "simulation.gate_opening_s": "Time the slide gate takes to uncover the outlet (a lab's gate).",
    "simulation.probe": "A diagnostic dump of the spheres near a site (why a run blew up); its own state point.",
    "simulation.probe.from_step": "First time step dumped.",
    "simulation.probe.to_step": "Last time step dumped.",
    "simulation.probe.every": "Steps between dumps.",
    "simulation.probe.centre_mm": "Centre of the dumped sphere of space.",
    "simulation.probe.radius_mm": "Its radius.",
    "jam": "Jam detection and the tap that clears it.",
    "jam.stall_time_s": "A jam: grains in the funnel and none out for this long.",
    "jam.max_taps": "Taps before a run is recorded as jammed.",
    "jam.tap_amplitude_mm": "Amplitude of the funnel's shake.",
    "jam.tap_period_s": "Period of one shake cycle.",
    "jam.tap_cycles": "Cycles per tap.",
    "post": "Post-processing.",
    "post.window": "Share of the pile height between which the flanks are fitted.",
    "post.views": "Camera azimuths of the multi-view AOR (the front photograph seen from each, averaged), evenly spread over 180°; the instrument, not part of a run's identity.",
    "campaign": "The calibration campaign that `ricecal run` drives.",
    "campaign.target_aor_deg": "The physical angle of repose to calibrate to.",
    "campaign.response": "Which AOR is calibrated: front photograph or azimuthal mean.",
    "campaign.strategy": "chain (the paper's), adaptive, or both side by side.",
    "campaign.folder": "Folder of the campaign's tables, figures and report, under output.",
    "campaign.retry_failed": "Rerun runs recorded as failed or timeout.",
    "campaign.retry_unstable": "Run a run that blew up once more at half its time step.",
    "campaign.screening": "Plackett-Burman screening.",
    "campaign.screening.runs": "PB run count (a multiple of 4, at least factors + 2).",
    "campaign.screening.generator": "cyclic (Plackett & Burman 1946, the paper's Table 4) or pyDOE3.",
    "campaign.screening.factors": "The screened factors.",
    "campaign.screening.ranges": "Low and high levels per factor.",
    "campaign.screening.alpha": "Factors with p < alpha go on.",
    "campaign.screening.top_k": "Or the k largest |effect| go on.",
    "campaign.screening.min_factors": "Filled up by |effect| to this many (said in the report).",
    "campaign.screening.max_factors": "At most this many go on (the largest).",
    "campaign.screening.significant": "The factors that go on, fixed by hand.",
    "campaign.steepest_ascent": "The steepest-ascent path.",
    "campaign.steepest_ascent.steps": "Points on the path.",
    "campaign.steepest_ascent.extend": "Steps the path may be continued by while its last step is the closest to the target.",
    "campaign.steepest_ascent.centre": "How the CCD's centre step is picked on the path: the step of least relative error (the paper's), or the step nearest where a monotone fit of the path's AOR crosses the target, or a step number given in the campaign file.",
    "campaign.steepest_ascent.start": "Start of a given path (the paper's Table 6).",
    "campaign.steepest_ascent.step": "Step of a given path.",
    "campaign.steepest_ascent.base_factor": "Derived path: the factor whose step is given.",
    "campaign.steepest_ascent.base_step": "Derived path: that factor's step.",
    "campaign.ccd": "Central composite design around the best path point.",
    "campaign.ccd.alpha": "Axial distance.",
    "campaign.ccd.center": "Centre points.",
    "campaign.ccd.face": "Where the axial points lie.",
    "campaign.choose": "Which point of the target curve is verified.",
    "campaign.choose.closest_to": "Nearest these values (e.g. a friction measured on an inclined plane).",
    "campaign.choose.solve_for": "The factor solved for.",
    "campaign.verification": "Verification at the chosen point.",
    "campaign.verification.replicates": "Replicates (other seeds).",
    "campaign.verification.seeds": "Their seeds.",
    "campaign.verification.refine": "Rounds of refinement after a missed verification, or one whose interval its added seeds could not settle (beyond the paper).",
    "campaign.jam_retry": "Rerun a jammed design point with more taps.",
    "campaign.jam_retry.max_taps": "Taps of the retry.",
    "campaign.verification.max_replicates": "How many replicates the verification may grow to before its verdict settles.",
    "campaign.verification.futility": "Stop adding seeds when those left are unlikely to settle the interval.",
    "campaign.targets": "The lab's measurements to calibrate against together (AOR, balance, pile height).",
    "campaign.targets.recording": "The recording whose repeats give the targets marked recording.",
    "campaign.targets.aor_deg": "The lab's angle of repose (front photographs).",
    "campaign.targets.discharge_rate_g_s": "The steady discharge rate a balance under the plate records.",
    "campaign.targets.pile_height_mm": "The settled pile's height.",
    "campaign.targets.discharge_start_s": "When the outflow starts, from the gate's first movement.",
    "campaign.targets.discharge_end_s": "When the outflow ends, from the gate's first movement.",
    "campaign.adaptive": "The adaptive search (Gaussian-process surrogates).",
    "campaign.adaptive.factors": "Searched factors and ranges.",
    "campaign.adaptive.second_response": "A second measured response, so that the answer is one point.",
    "campaign.adaptive.second_response.key": "Which response.",
    "campaign.adaptive.second_response.target": "Its measured value (unit of the response).",
    "campaign.adaptive.second_response.tolerance_pct": "Its tolerance.",
    "campaign.adaptive.tolerance_pct": "AOR tolerance (the paper's criterion: 3 %).",
    "campaign.adaptive.budget": "Simulations in all, verification and retries included.",
    "campaign.adaptive.after_screening": "The factors come from this campaign's screening, whose runs count for the adaptive search too.",
    "campaign.adaptive.replicate": "When the surrogate's best point was simulated already: run it again with a new seed (up to 3 runs near it) instead of exploring; auto does so when one run's seed scatter exceeds the tolerance. Off by default: ricecal bench-adaptive measured no gain.",
    "campaign.adaptive.initial": "Latin-hypercube start points.",
    "campaign.adaptive.seed": "Seed of the start design.",
    "campaign.adaptive.noise_sd": "Fixed seed scatter of the responses (instead of fitting it).",
    "synth": "The synthetic lab of `ricecal synth`.",
    "synth.mm_per_px": "Camera scale in the plane of the pile axis.",
    "synth.noise_sigma": "Sensor noise.",
    "synth.blur_px": "Gaussian blur.",
    "synth.gradient": "Linear lighting gradient (share of the grey level).",
    "synth.vignetting": "Vignetting (share).",
    "synth.jpeg_quality": "JPEG round trip at this quality (none: PNG).",
    "synth.polarity": "dark pile on a bright backdrop, or bright on dark.",
    "synth.balance_interval_s": "Balance sampling interval.",
    "synth.balance_noise_g": "Balance noise (sd).",
    "synth.balance_resolution_g": "Balance readability.",
    "synth.label": "Sample label written into the recording.",
    "synth.seed": "Seed of the imaging and balance noise.",
    "synth.stated_rig": "A mis-measured rig: what the lab writes down.",
    "diagnose": "`ricecal diagnose` settings.",
    "diagnose.factors": "Factors calibrated to the recording, with their ranges.",
    "diagnose.responses": "Observables the base model is fitted to.",
    "diagnose.held_out": "Observables never fitted.",
    "diagnose.candidates": "Candidate physics to attribute the misfit to.",
    "diagnose.design_seeds": "Seeds per calibration design point.",
    "diagnose.detection_from": "Where no candidate is probed, take what this rig can see from this diagnosis.json.",
    "diagnose.probe_seeds": "Seeds per candidate probe and modelled setting.",
    "diagnose.views": "Camera azimuths, evenly spread over 180 deg, each simulated pile is measured from; a seed's pile observables are the means over its views (1: the front view, as one photograph).",
    "diagnose.tie_seeds": "Seeds the best setting of each tied candidate is simulated at again before a tie is left.",
    "diagnose.alpha": "Significance level of the misfit and attribution tests.",
    "diagnose.bic_margin": "BIC drop a candidate needs.",
    "diagnose.min_share": "Share of the misfit a named candidate must remove once simulated.",
    "diagnose.attribute_always": "Rank the catalogue even when the residuals are noise.",
    "diagnose.via": "Measure simulated piles as the camera sees them (photo) or from the dump.",
    "diagnose.instrument": "Add the measured photo-versus-silhouette disagreement to every standard error.",
    "diagnose.model_steps": "Simulations of the recalibrated model.",
}


def _example_design() -> tuple[dict, Path]:
    """The shipped ``ci.yaml`` with every optional section added (its values pass validation)."""
    campaigns = resource_dir("campaigns")
    data = yaml.safe_load((campaigns / "ci.yaml").read_text(encoding="utf-8"))
    data["simulation"] = {**data.get("simulation", {}), "probe": {"from_step": 1, "to_step": 2,
                                                                  "centre_mm": [0, 0, 0], "radius_mm": 5}}
    data["runs"] = [{"friction_rr": 0.5}]
    data["synth"] = {}
    data["diagnose"] = {}
    return data, campaigns


def trace_design_keys() -> Trace:
    """Every key of a design file, as the validators check it."""
    data, base = _example_design()
    token = _design._TRACING_ALL.set(True)
    try:
        with tracing() as trace:
            d = _design.design_from_mapping(data, "ci.yaml", base_dir=base)
            parse_campaign(d.extra["campaign"], d.source, len(d.seeds))
            parse_synth(d.extra["synth"], d.source)
            parse_diagnose(d.extra["diagnose"], d.source, 2)
    finally:
        _design._TRACING_ALL.reset(token)
    return trace


def design_keys(trace: Trace | None = None) -> dict[str, KeyInfo]:
    """The documented keys: list items as ``[]``, children of factor-keyed mappings and of ``runs[]``
    left out (their parent says what they take)."""
    trace = trace or trace_design_keys()
    keys: dict[str, KeyInfo] = {}
    for k, info in trace.keys.items():
        k = re.sub(r"\[\d+\]", "[]", k)
        if k.startswith("runs[]"):
            continue
        keys.setdefault(k, info)
    mapped = [k for k, v in keys.items() if v.kind == "factors"]
    return {k: v for k, v in keys.items() if not any(k.startswith(m + ".") for m in mapped)}


def _unit(key: str) -> str:
    if key in UNIT_OF:
        return UNIT_OF[key]
    leaf = key.rsplit(".", 1)[-1]
    return next((u for end, u in UNITS if leaf.endswith(end)), "")


def _num(x: float) -> str:
    return f"{round(x, 12):g}"


def _range(info: KeyInfo) -> str:
    parts = []
    if info.kind in ("number", "integer") or (info.kind == "list" and info.item in ("number", "integer")):
        lo, hi = info.lo, info.hi
        if math.isfinite(lo) and math.isfinite(hi):
            parts.append(f"{'(' if info.open_lo else '['}{_num(lo)}, {_num(hi)}{')' if info.open_hi else ']'}")
        elif math.isfinite(lo):
            parts.append(f"{'>' if info.open_lo else '≥'} {_num(lo)}")
        elif math.isfinite(hi):
            parts.append(f"≤ {_num(hi)}")
    if info.choices:
        parts.append(" \\| ".join(f"`{str(c).lower() if isinstance(c, bool) else c}`" for c in info.choices))
    if info.note:
        parts.append(info.note)
    return "; ".join(parts)


def _default(info: KeyInfo) -> str:
    d = info.default
    if d is None:
        return "none" if info.kind not in ("mapping",) else ""
    if d == REQUIRED:
        return "**required**"
    if isinstance(d, bool):
        return f"`{str(d).lower()}`"
    if isinstance(d, float):
        return f"`{_num(d)}`"
    if isinstance(d, (int, list)):
        return f"`{json.dumps(d)}`"
    if isinstance(d, str) and (" " in d or d.startswith("{")):
        return d
    return f"`{d}`"


def _kind(info: KeyInfo) -> str:
    if info.kind == "list":
        return {"factors": "list of factor mappings", "choice": "list of names"}.get(
            info.item, f"list of {info.item}s" if info.item else "list")
    if info.kind == "factors":
        return "mapping"
    return info.kind


def reference_markdown(keys: dict[str, KeyInfo] | None = None) -> str:
    """``docs/reference.md``: one table per section."""
    keys = keys if keys is not None else design_keys()
    lines = ["# Design file reference", "",
             "Every key a design YAML may hold, with the type, unit, default and allowed range that ricecal's "
             "validators apply when the file is loaded (a bad value is one line naming the key, exit code 2). "
             "Generated from those validators by `ricecal reference`; do not edit by hand. Editors can check a "
             "design against [design.schema.json](design.schema.json) (JSON Schema, generated the same way).", ""]
    for section, title in SECTIONS.items():
        rows = [k for k in sorted(keys) if (k.split(".")[0] == section and "." in k) or
                (section == "" and "." not in k and k not in SECTIONS)]
        if not rows:
            continue
        lines += [f"## {f'`{section}:` ' if section else ''}{title}", "",
                  "| key | type | unit | default | allowed | meaning |", "|---|---|---|---|---|---|"]
        for k in rows:
            info = keys[k]
            lines.append(f"| `{k}` | {_kind(info)} | {_unit(k)} | {_default(info)} | {_range(info)} | "
                         f"{MEANING.get(k, '')} |")
        lines.append("")
    return "\n".join(lines)


def _schema_of(info: KeyInfo, key: str) -> dict[str, Any]:
    s: dict[str, Any] = {}
    desc = " ".join(x for x in (MEANING.get(key, ""), _unit(key) and f"Unit: {_unit(key)}.") if x)
    if desc:
        s["description"] = desc
    num = {"number": "number", "integer": "integer"}
    if info.kind in num:
        s["type"] = num[info.kind]
        if math.isfinite(info.lo):
            s["exclusiveMinimum" if info.open_lo else "minimum"] = info.lo
        if math.isfinite(info.hi):
            s["exclusiveMaximum" if info.open_hi else "maximum"] = info.hi
        if info.default is None:
            s["type"] = [num[info.kind], "null"]
    elif info.kind == "boolean":
        s["type"] = "boolean"
    elif info.kind == "choice":
        words = [c for c in info.choices if not (isinstance(c, str) and c.startswith("<"))]
        enum = {"enum": words + ([None] if info.default is None else [])}
        # a "<step>"-like placeholder: a whole number is allowed beside the words
        s.update(enum if len(words) == len(info.choices) else {"anyOf": [enum, {"type": "integer", "minimum": 1}]})
    elif info.kind in ("name", "path"):
        s["type"] = ["string", "null"] if info.default is None else "string"
    elif info.kind == "list":
        item = {"number": {"type": "number"}, "integer": {"type": "integer"},
                "choice": {"enum": list(info.choices)}}.get(info.item, {})
        s["type"] = ["array", "null"] if info.default is None else "array"
        if item:
            s["items"] = item
    elif info.kind in ("mapping", "factors"):
        s["type"] = ["object", "null"] if info.default is None else "object"
    elif info.kind == "target":   # campaign.targets.<key>: the word recording, or {value, uncertainty | sd, repeats}
        s["anyOf"] = [{"enum": ["recording"]}, {"type": "object"}] + ([{"type": "null"}] if info.default is None else [])
    if isinstance(info.default, (bool, int, float, list)) and info.default != REQUIRED:
        s["default"] = info.default
    return s


def design_schema(trace: Trace | None = None) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a design file."""
    trace = trace or trace_design_keys()
    keys = design_keys(trace)
    root: dict[str, Any] = {"$schema": "https://json-schema.org/draft/2020-12/schema",
                            "$id": "https://ricecal.example/design.schema.json",
                            "title": "ricecal design", "type": "object", "properties": {},
                            "required": sorted(k for k, v in keys.items() if "." not in k and v.default == REQUIRED),
                            "additionalProperties": False}
    nodes = {"": root}
    for k in sorted(keys, key=lambda x: (x.count("."), x)):
        parent, _, leaf = k.rpartition(".")
        node = nodes.get(parent)
        if node is None:
            continue
        node.setdefault("properties", {})[leaf] = child = _schema_of(keys[k], k)
        nodes[k] = child
        if keys[k].default == REQUIRED and parent:
            node.setdefault("required", []).append(leaf)
    for section, allowed in trace.sections.items():
        node = nodes.get(section)
        if node is not None and all((f"{section}.{a}" if section else a) in keys for a in allowed):
            node["additionalProperties"] = False
    if "runs" in root["properties"]:
        root["properties"]["runs"]["items"] = {"type": "object",
                                               "properties": {f: {"type": "number"} for f in
                                                              root["properties"]["factors"]["properties"]},
                                               "additionalProperties": False}
    return root


def write_reference(docs_dir: str | Path) -> list[Path]:
    """Write ``reference.md`` and ``design.schema.json`` into ``docs_dir``."""
    docs = Path(docs_dir)
    docs.mkdir(parents=True, exist_ok=True)
    trace = trace_design_keys()
    md, js = docs / "reference.md", docs / "design.schema.json"
    md.write_text(reference_markdown(design_keys(trace)) + "\n", encoding="utf-8")
    js.write_text(json.dumps(design_schema(trace), indent=2, ensure_ascii=False) + "\n", encoding="utf-8")
    return [md, js]
