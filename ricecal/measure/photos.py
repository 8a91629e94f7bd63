"""``ricecal measure``: angle of repose from photos or a recording folder, and the same
measurement applied to a simulated pile rendered as a photo.

Per photo: AOR left / right / mean with the fit window, and an annotated PNG (boundary
and fitted lines). Over the repeats of a recording: mean and standard deviation.
"""

from __future__ import annotations

import json
import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from ricecal.errors import InputError
from ricecal.model.particles import Particles
from ricecal.measure.photo import PhotoMeasurement, annotate, measure_photo, render_silhouette
from ricecal.measure.recording import RECORDING_NAME, load_recording

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PhotoRow:
    """One measured photo and where its annotated image went."""

    photo: Path
    measurement: PhotoMeasurement
    annotated: Path

    def to_dict(self) -> dict:
        a = self.measurement.aor
        return {"photo": str(self.photo), "annotated": str(self.annotated), "aor_deg": a.aor_deg,
                "aor_left_deg": a.aor_left_deg, "aor_right_deg": a.aor_right_deg, "r2_left": a.r2_left,
                "r2_right": a.r2_right, "pile_height_mm": a.pile_height_mm, "base_radius_mm": a.base_radius_mm,
                "window": list(a.window), "units": self.measurement.profile.meta.get("units", "mm"),
                "plate_tilt_deg": self.measurement.plate_tilt_deg, "polarity": self.measurement.polarity}


def measure_photos(photos: Sequence[Path], mm_per_px: float | None, plate_row_px: float | None = None,
                   out_dir: Path | None = None, grain_thickness_mm: float | None = None) -> list[PhotoRow]:
    """Measure each photo and write ``<stem>.aor.png`` next to it (or into ``out_dir``).

    ``grain_thickness_mm`` (a recording's grain) tells grains lying on the plate from a plate edge.
    """
    rows = []
    for p in photos:
        p = Path(p)
        if not p.is_file():
            raise InputError(f"{p}: photo not found")
        m = measure_photo(p, mm_per_px=mm_per_px, plate_row_px=plate_row_px, grain_thickness_mm=grain_thickness_mm)
        target = (Path(out_dir) if out_dir else p.parent) / f"{p.stem}.aor.png"
        target.parent.mkdir(parents=True, exist_ok=True)
        annotate(m, p, target)
        rows.append(PhotoRow(p, m, target))
    return rows


def summary(rows: Sequence[PhotoRow]) -> dict:
    """Mean and spread over repeats (sample standard deviation, n-1)."""
    def stats(v: list[float]) -> dict:
        arr = np.asarray(v, float)
        sd = float(arr.std(ddof=1)) if arr.size > 1 else math.nan
        return {"mean": float(arr.mean()), "sd": sd, "n": int(arr.size)}

    return {"aor_deg": stats([r.measurement.aor.aor_deg for r in rows]),
            "aor_left_deg": stats([r.measurement.aor.aor_left_deg for r in rows]),
            "aor_right_deg": stats([r.measurement.aor.aor_right_deg for r in rows])}


def measure_particles_as_photo(particles: Particles, mm_per_px: float = 0.125, view: str = "front",
                               seed: int = 0) -> PhotoMeasurement:
    """Render a simulated pile as the recording's camera sees it and measure that image.

    The camera is orthographic; its plate row is known exactly, as a calibrated lab camera's.
    """
    img, row = render_silhouette(particles, mm_per_px=mm_per_px, view=view, seed=seed, return_plate_row=True)
    return measure_photo(img, mm_per_px=mm_per_px, plate_row_px=row)


def _finite(v):
    """``v`` with every non-finite float replaced by None (strict JSON)."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_finite(x) for x in v]
    return v


def _fmt(x: float) -> str:
    return "  --  " if x is None or not math.isfinite(x) else f"{x:6.2f}"


def measure_command(paths: Sequence[str], mm_per_px: float | None = None, as_json: bool = False,
                    out_dir: str | None = None) -> str:
    """Implementation of ``ricecal measure``: the table (or JSON) the CLI prints.

    Returns
    -------
    str
        One line per photo (AOR left, right, mean in deg, annotated image), then the mean over
        the photos and, for a recording, the lab's reported angle; or a JSON document.
    """
    ps = [Path(p) for p in paths]
    recording = None
    if len(ps) == 1 and (ps[0].is_dir() or ps[0].name == RECORDING_NAME):
        recording = load_recording(ps[0])
        scale = mm_per_px if mm_per_px is not None else recording.camera.mm_per_px
        rows = measure_photos(recording.photos, scale, recording.camera.plate_row_px,
                              Path(out_dir) if out_dir else recording.folder / "annotated",
                              recording.grain.thickness_mm)
    else:
        if mm_per_px is not None and (not math.isfinite(mm_per_px) or mm_per_px <= 0):
            raise InputError(f"--mm-per-px must be a positive number, got {mm_per_px}")
        rows = measure_photos(ps, mm_per_px, None, Path(out_dir) if out_dir else None)
    summ = summary(rows)
    if as_json:
        doc = {"photos": [r.to_dict() for r in rows], "summary": summ}
        if recording is not None:
            doc["recording"] = str(recording.folder)
            doc["measured_aor_deg"] = recording.measured_aor_deg
        return json.dumps(_finite(doc), indent=2, allow_nan=False)
    lines = [f"{'photo':40s} {'left':>6s} {'right':>6s} {'mean':>6s}  annotated"]
    for r in rows:
        a = r.measurement.aor
        lines.append(f"{r.photo.name[:40]:40s} {_fmt(a.aor_left_deg)} {_fmt(a.aor_right_deg)} {_fmt(a.aor_deg)}  "
                     f"{r.annotated}")
    s = summ["aor_deg"]
    sd = "" if not math.isfinite(s["sd"]) else f" ± {s['sd']:.2f}"
    lines.append(f"mean over {s['n']} photo(s): {s['mean']:.2f}{sd} deg (left {summ['aor_left_deg']['mean']:.2f}, "
                 f"right {summ['aor_right_deg']['mean']:.2f}); fit window {rows[0].measurement.aor.window}")
    if recording is not None and recording.measured_aor_deg is not None:
        lines.append(f"lab reported {recording.measured_aor_deg:.2f} deg; difference "
                     f"{s['mean'] - recording.measured_aor_deg:+.2f} deg")
    return "\n".join(lines)
