"""``ricecal synth TRUTH.yaml OUT_DIR``: a recording made from a truth simulation.

TRUTH.yaml is a design (any physics the deck supports: factors, ``contact:`` with
cohesion, ...) with one set of factors; each of its seeds is one lab repeat. It may hold
a ``synth:`` mapping of how the "lab" measures:

.. code-block:: yaml

    synth:
      mm_per_px: 0.125          # camera scale in the plane of the pile axis, mm/px
      noise_sigma: 4.0          # sensor noise, grey levels (0-255)
      blur_px: 1.0              # defocus, Gaussian sigma in px
      gradient: 0.15            # uneven lighting across the image (0.15: 92.5 % to 107.5 %)
      vignetting: 0.1           # darker corners (0.1: corners at 90 %)
      jpeg_quality: null        # e.g. 80: JPEG artefacts (the files stay PNG)
      polarity: dark            # dark grains on a bright backdrop, or bright
      balance_interval_s: 0.02  # balance sampling interval, s
      balance_noise_g: 0.01     # balance noise (standard deviation), g
      balance_resolution_g: 0.01  # balance readability, g (0: none)
      label: null               # sample label written (default sample.label)
      seed: 0                   # seed of the imaging and balance noise
      stated_rig: {}            # rig values the "lab" writes down instead of the true ones
                                # (e.g. {outlet_height_mm: 20}: a mis-measured rig)

The truth runs go through the normal runner, cached in the design's ``output``. Each
final pile is rendered as the front camera sees it (:func:`ricecal.measure.photo.render_silhouette`,
one image size for all repeats so one ``camera.plate_row_px`` holds) with the camera
effects above; each discharge becomes the balance record under the plate: the mass that
left the outlet delayed by the fall to the plate (sqrt(2 h / g)), sampled, noisy and
rounded to the readability. OUT_DIR gets ``recording.yaml`` (the photograph issue's
schema), ``photos/repeatN.png`` and ``discharge/repeatN.csv``. Nothing in it names the
truth's physics, factors, contact model, seeds or run hashes.
"""

from __future__ import annotations

import logging
import math
import shutil
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping, Sequence

import cv2
import numpy as np
import yaml

from ricecal.model.design import Design, load_design
from ricecal.measure.discharge import DischargeCurve, arrival_curve
from ricecal.errors import ConfigError, InputError, RunError
from ricecal.model.keys import note, note_section
from ricecal.measure.imaging import camera_effects, jpeg_roundtrip
from ricecal.measure.recording import RECORDING_NAME
from ricecal.diagnose.simrun import FinishedRun, load_finished_run
from ricecal.measure.render import LEVELS, render_silhouette

log = logging.getLogger(__name__)

#: What OUT_DIR may already hold: an earlier synth output (replaced) or ``ricecal measure``'s images.
OWN_ENTRIES = {RECORDING_NAME, "photos", "discharge", "annotated", "grains.csv"}
#: Space around the tallest and widest pile in the photos, and the plate edge drawn, mm.
MARGIN_MM, PLATE_EDGE_MM = 10.0, 3.0


@dataclass(frozen=True)
class SynthSpec:
    """How the synthetic lab measures (YAML ``synth:``; units in the module docstring)."""

    mm_per_px: float = 0.125
    noise_sigma: float = 4.0
    blur_px: float = 1.0
    gradient: float = 0.15
    vignetting: float = 0.1
    jpeg_quality: int | None = None
    polarity: str = "dark"
    balance_interval_s: float = 0.02
    balance_noise_g: float = 0.01
    balance_resolution_g: float = 0.01
    label: str | None = None
    seed: int = 0
    stated_rig: Mapping[str, float] | None = None


#: key -> (lowest, highest, lowest allowed too) of the numeric settings
_RANGES = {"mm_per_px": (0.0, 10.0, False), "noise_sigma": (0.0, 60.0, True), "blur_px": (0.0, 20.0, True),
           "gradient": (0.0, 0.9, True), "vignetting": (0.0, 0.9, True), "jpeg_quality": (1, 100, True),
           "balance_interval_s": (0.0, 10.0, False), "balance_noise_g": (0.0, 100.0, True),
           "balance_resolution_g": (0.0, 100.0, True), "seed": (0, 2 ** 32 - 1, True)}


def parse_synth(raw: Any, source: str | None = None) -> SynthSpec:
    """Validate a design's ``synth:`` mapping.

    Raises
    ------
    ConfigError
        Unknown key or bad value, named ``synth.<key>``.
    """
    names = [f.name for f in fields(SynthSpec)]
    note("synth", "mapping")
    note_section("synth.", names)
    d = SynthSpec()
    for f in fields(SynthSpec):
        if f.name in _RANGES:
            lo, hi, closed = _RANGES[f.name]
            note(f"synth.{f.name}", "integer" if f.name in ("jpeg_quality", "seed") else "number",
                 default=getattr(d, f.name), lo=lo, hi=hi, open_lo=not closed)
    note("synth.polarity", "choice", default=d.polarity, choices=tuple(LEVELS))
    note("synth.label", "name", default="the design's sample.label")
    note("synth.stated_rig", "factors", default=None,
         note="{rig key: value}: rig values the lab writes down instead of the true ones")
    if raw is None:
        return SynthSpec()
    if not isinstance(raw, Mapping):
        raise ConfigError("synth", f"must be a mapping of camera and balance settings, got {type(raw).__name__}",
                          source)
    kw: dict[str, Any] = {}
    for key, value in raw.items():
        if key not in names:
            raise ConfigError(f"synth.{key}", f"unknown key; allowed keys are {', '.join(sorted(names))}", source)
        if value is None and key in ("jpeg_quality", "label", "stated_rig"):
            continue
        if key == "stated_rig":
            kw[key] = _stated_rig(value, source)
            continue
        if key == "polarity":
            if value not in LEVELS:
                raise ConfigError("synth.polarity", f"must be one of {', '.join(LEVELS)}, got {value!r}", source)
        elif key == "label":
            if not isinstance(value, str) or not value.strip():
                raise ConfigError("synth.label", f"must be a sample label, got {value!r}", source)
        else:
            lo, hi, closed = _RANGES[key]
            whole = key in ("jpeg_quality", "seed")
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                    or (whole and not float(value).is_integer()):
                raise ConfigError(f"synth.{key}", f"must be a {'whole ' if whole else ''}number, got {value!r}",
                                  source)
            if not ((lo <= value) if closed else (lo < value)) or value > hi:
                raise ConfigError(f"synth.{key}", f"must lie in {'[' if closed else '('}{lo:g}, {hi:g}], "
                                  f"got {value!r}", source)
            value = int(value) if whole else float(value)
        kw[key] = value
    return SynthSpec(**kw)


def _stated_rig(value: Any, source: str | None) -> dict[str, float]:
    """Validate ``synth.stated_rig``: rig keys with the numbers the lab writes down."""
    from ricecal.model.rig import RigSpec

    if not isinstance(value, Mapping):
        raise ConfigError("synth.stated_rig", f"must be a mapping of rig keys to numbers, got {value!r}", source)
    allowed = set(RigSpec().as_dict()) - {"n_segments", "plate"}
    out = {}
    for k, v in value.items():
        if k not in allowed:
            raise ConfigError(f"synth.stated_rig.{k}", f"unknown rig key; use one of {', '.join(sorted(allowed))}",
                              source)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
            raise ConfigError(f"synth.stated_rig.{k}", f"must be a positive number, got {v!r}", source)
        out[str(k)] = float(v)
    return out


def frame_size(runs: Sequence[FinishedRun], mm_per_px: float) -> tuple[int, int]:
    """(width, height) in px of one camera frame that holds every pile with a margin.

    The plate surface is at 80 % of the height (as :func:`render_silhouette` draws it), so
    the plate row is 0.8 x height for every photo.
    """
    u = max(float(np.max(np.abs(r.particles.positions_m[:, 0]) + r.particles.radii_m)) for r in runs) * 1e3
    z = max(float(np.max(r.particles.positions_m[:, 2] + r.particles.radii_m)) for r in runs) * 1e3
    width = int(math.ceil(2.0 * (u + MARGIN_MM) / mm_per_px)) + 1
    height = int(math.ceil(max((z + MARGIN_MM) / 0.8, (PLATE_EDGE_MM + 2.0) / 0.2) / mm_per_px))
    return width, height


def synth_photo(run: FinishedRun, spec: SynthSpec, size: tuple[int, int], rng: np.random.Generator) -> np.ndarray:
    """The front photo of one settled pile with the camera effects of ``spec`` (uint8 grey)."""
    return photo_of(run.particles, spec, size, rng)


def photo_of(particles, spec: SynthSpec, size: tuple[int, int] | None, rng: np.random.Generator) -> np.ndarray:
    """:func:`synth_photo` of bare particles (SI, plate z = 0); ``size`` None: the pile's own frame."""
    img = render_silhouette(particles, mm_per_px=spec.mm_per_px, view="front", image_size=size,
                            polarity=spec.polarity, plate_thickness_mm=PLATE_EDGE_MM, blur_sigma=0.0,
                            seed=int(rng.integers(2 ** 31)))
    out = camera_effects(img, rng, gradient=spec.gradient, vignetting=spec.vignetting, blur_sigma=spec.blur_px,
                         noise_sigma=spec.noise_sigma)
    return jpeg_roundtrip(out, spec.jpeg_quality) if spec.jpeg_quality is not None else out


def balance_record(outflow: DischargeCurve, outlet_height_mm: float, spec: SynthSpec,
                   rng: np.random.Generator) -> DischargeCurve:
    """What a balance under the plate logs: mass (g) every ``balance_interval_s`` from gate opening.

    The outflow is delayed by the fall from the outlet (:func:`ricecal.measure.discharge.arrival_curve`),
    sampled by linear interpolation, given Gaussian noise of ``balance_noise_g`` and
    rounded to ``balance_resolution_g``.
    """
    arrived = arrival_curve(outflow, outlet_height_mm)
    n = int(math.floor(arrived.t_s[-1] / spec.balance_interval_s + 1e-9)) + 1
    t = np.arange(max(n, 2)) * spec.balance_interval_s
    m = np.interp(t, arrived.t_s, arrived.mass_g)
    if spec.balance_noise_g:
        m = m + rng.normal(0.0, spec.balance_noise_g, t.size)
    if spec.balance_resolution_g:
        m = np.round(m / spec.balance_resolution_g) * spec.balance_resolution_g
    return DischargeCurve(np.round(t, 9), m + 0.0, "balance")  # + 0.0: no "-0.000000" in the CSV


def _check_out(out_dir: Path, design: Design) -> Path:
    """The resolved recording folder; refuses one that holds, or lies in, the truth runs or other files."""
    out = out_dir.resolve()
    runs = design.output_dir.resolve()
    if out == runs or runs in out.parents or out in runs.parents:
        raise InputError(f"{out_dir}: the recording folder must be apart from the truth runs ({runs}); "
                         "a recording that holds its truth conceals nothing")
    if out.exists() and not out.is_dir():
        raise InputError(f"{out_dir}: exists and is not a folder")
    if out.is_dir():
        other = sorted(p.name for p in out.iterdir() if p.name not in OWN_ENTRIES)
        if other:
            raise InputError(f"{out_dir}: holds other files ({', '.join(other[:3])}); give a new or empty folder")
    return out


def _prepare_out(out_dir: Path, design: Design) -> Path:
    """:func:`_check_out`, then remove an earlier synth output there."""
    out = _check_out(out_dir, design)
    for name in OWN_ENTRIES:
        p = out / name
        if p.is_dir():
            shutil.rmtree(p)
        elif p.exists():
            p.unlink()
    out.mkdir(parents=True, exist_ok=True)
    return out


def write_recording(design: Design, spec: SynthSpec, runs: Sequence[FinishedRun], out_dir: str | Path) -> Path:
    """Write the recording of ``runs`` (one per repeat) into ``out_dir``; returns recording.yaml.

    Only what a lab states is written: sample label, grain size, fill mass, rig, camera,
    the gate's opening time, photos and balance records (not the kernel mass).
    """
    if not runs:
        raise InputError("no settled truth run to make a recording from")
    out = _prepare_out(Path(out_dir), design)
    (out / "photos").mkdir()
    size = frame_size(runs, spec.mm_per_px)
    photos, curves = [], []
    for i, run in enumerate(runs, start=1):
        rng = np.random.default_rng([spec.seed, i])
        name = f"photos/repeat{i}.png"
        if not cv2.imwrite(str(out / name), synth_photo(run, spec, size, rng)):
            raise InputError(f"{out / name}: cannot write the photo")
        photos.append(name)
        if run.outflow is not None:
            curves.append(balance_record(run.outflow, run.rig.outlet_height_mm, spec, rng))
    doc: dict[str, Any] = {"sample": spec.label or design.sample.label}
    g = design.sample.grain
    if design.sample.grains_csv:
        shutil.copyfile(design.sample.grains_csv, out / "grains.csv")
        doc["grains_csv"] = "grains.csv"
    else:
        doc["grain"] = {"length_mm": g.length_mm, "width_mm": g.width_mm, "thickness_mm": g.thickness_mm}
    doc["fill_mass_g"] = design.fill_mass_g
    doc["rig"] = {k: v for k, v in design.rig.as_dict().items() if k != "n_segments"}  # a mesh setting
    doc["rig"].update(spec.stated_rig or {})  # what the lab wrote down, right or wrong
    doc["camera"] = {"view": "front", "mm_per_px": spec.mm_per_px, "plate_row_px": 0.8 * size[1]}
    # the truth's gate, as a lab that timed its gate states it (t = 0 of the balance records)
    opening = design.simulation.gate_opening_s or design.rig.default_gate_opening_s()
    doc["gate"] = {"opening_s": float(f"{opening:.6g}")}
    doc["photos"] = photos
    if len(curves) == len(runs):
        (out / "discharge").mkdir()
        doc["discharge"] = []
        for i, curve in enumerate(curves, start=1):
            curve.to_csv(out / f"discharge/repeat{i}.csv")
            doc["discharge"].append(f"discharge/repeat{i}.csv")
    elif curves:
        log.warning("only %d of %d runs have a discharge record; the recording has no discharge curves",
                    len(curves), len(runs))
    path = out / RECORDING_NAME
    path.write_text(yaml.safe_dump(doc, sort_keys=False, default_flow_style=None), encoding="utf-8")
    log.info("recording of %d repeats written to %s", len(runs), path)
    return path


def truth_runs(records) -> list[FinishedRun]:
    """The settled runs of a truth batch, in seed order; jammed ones are skipped (a lab repeats those).

    Raises
    ------
    RunError
        A run failed or timed out, or none settled.
    """
    bad = [r for r in records if (r.result or {}).get("status") not in ("ok", "jammed")]
    if bad:
        res = bad[0].result or {}
        raise RunError(f"truth run {bad[0].run_dir} is {res.get('status', 'missing')}: "
                       f"{' '.join(str(res.get('error', '')).split())}")
    ok = [r for r in records if r.result["status"] == "ok"]
    if len(ok) < len(records):
        log.warning("%d of %d truth runs jammed; the recording has %d repeats", len(records) - len(ok), len(records),
                    len(ok))
    if not ok:
        raise RunError("every truth run jammed; no pile to photograph")
    return [load_finished_run(r.run_dir) for r in ok]


def synth_command(truth: str | Path, out_dir: str | Path, workers: int | None = None,
                  timeout_s: float | None = None, progress: bool = True) -> tuple[Path, int]:
    """Implementation of ``ricecal synth``: run (or reuse) the truth, write the recording.

    Returns
    -------
    (Path, int)
        ``recording.yaml`` and the number of repeats in it.
    """
    from ricecal.sim.launcher import Liggghts
    from ricecal.sim.runner import run_design
    from ricecal.sim.site import load_site

    design = load_design(truth)
    spec = parse_synth(design.extra.get("synth"), design.source)
    if design.extra.get("campaign") is not None:
        raise ConfigError("campaign", "a truth design is one state point repeated over seeds, not a campaign",
                          design.source)
    if len(design.runs) != 1:
        raise ConfigError("runs", f"a truth design has one set of factors (its seeds are the repeats), "
                          f"got {len(design.runs)} runs", design.source)
    _check_out(Path(out_dir), design)  # refuse a bad folder before any simulation
    site = load_site()
    executor = None
    if site.executor != "local":
        from ricecal.sim.executors import make_executor

        executor = make_executor(site, workers or site.workers)
    try:
        records = run_design(design, Liggghts(site), workers or site.workers, timeout_s=timeout_s or site.timeout_s,
                             progress=progress, executor=executor)
    finally:
        if executor is not None:
            executor.close()
    runs = truth_runs(records)
    return write_recording(design, spec, runs, out_dir), len(runs)
