"""Recordings: a lab's (or a synthetic) angle-of-repose test, as ``recording.yaml`` + files.

Schema (validated on load; paths are relative to the YAML's folder)::

    sample: HWR                 # label
    grain: {length_mm: 6.83, width_mm: 1.98, thickness_mm: 1.70}   # or grains_csv: grains.csv
    fill_mass_g: 40.0
    rig: {outlet_diameter_mm: 15, tube_length_mm: 50, outlet_height_mm: 50,
          cone_half_angle_deg: 30, top_diameter_mm: 80, plate: stainless_steel}  # last three optional
    camera: {view: front, mm_per_px: 0.125}   # plate_row_px optional
    photos: [photos/repeat1.png, photos/repeat2.png]           # one per repeat
    discharge: [discharge/repeat1.csv, discharge/repeat2.csv]  # optional; columns t_s,mass_g
    measured_aor_deg: 32.38     # optional: what the lab reported
    thousand_kernel_weight_g: 17.9   # optional: mass of 1000 kernels, g (a standard rice measurement)
    gate: {opening_s: 0.06}     # optional: how the gate opened (below); default unknown
    balance: {weighs: plate}    # optional: what the balance weighs (below); default outflow

Discharge CSVs are a balance's record: cumulative mass (g) against time (s) with
t = 0 when the gate started to open.

- ``balance.weighs``: ``outflow`` (the default) if the balance weighs everything that has left the
  funnel (a catch pan wider than any grain rolls, or a load cell under the funnel); ``plate`` if it
  carries only the plate (``rig.plate_radius_mm``), so that a grain that rolls off the plate's edge
  is not weighed. The simulated balance weighs the same: with ``plate``, the grains still in the
  simulation box, whose side walls stand at the plate's radius.

What a lab may not know, and what is then aligned so that it does not matter:

- ``gate``: ``{opening_s: s}``, the time from the gate's first movement until the outlet is
  fully open (the simulation's slide gate then opens in the same time, and t = 0 is the
  first movement in both); or ``unknown`` (the default). Unknown, the discharge curves of
  the recording and of every simulation are aligned at their first outflow
  (:data:`ricecal.measure.discharge.FIRST` of the mass out), so the start and end times count
  from there and the rig's gate speed drops out.
- ``thousand_kernel_weight_g``: known, the simulated clump's density is set so that one clump
  weighs one kernel, and the fill holds as many grains as the lab's. Unknown, the design's
  density stands (and with it the grain count), which ``diagnose.factors`` may calibrate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import pandas as pd
import yaml

from ricecal.errors import ConfigError, InputError
from ricecal.measure.discharge import WEIGHS
from ricecal.model.rig import RigSpec
from ricecal.model.grain import GrainDims

RECORDING_NAME = "recording.yaml"
KEYS = {"sample", "grain", "grains_csv", "fill_mass_g", "rig", "camera", "photos", "discharge",
        "measured_aor_deg", "thousand_kernel_weight_g", "gate", "balance"}
GATE_KEYS = {"opening_s"}
BALANCE_KEYS = {"weighs"}
CAMERA_KEYS = {"view", "mm_per_px", "plate_row_px"}
VIEWS = ("front", "side")


@dataclass(frozen=True)
class Camera:
    """Camera of a recording: view direction, scale (mm per pixel in the plane of the pile
    axis) and optionally the image row of the plate line (pixels from the top)."""

    view: str = "front"
    mm_per_px: float | None = None
    plate_row_px: float | None = None


@dataclass(frozen=True)
class Gate:
    """How the recording's gate opened: ``opening_s`` (first movement to fully open, s) or None
    (unknown: discharge curves are aligned at the first outflow)."""

    opening_s: float | None = None

    @property
    def known(self) -> bool:
        """Whether the opening time is known."""
        return self.opening_s is not None


@dataclass(frozen=True)
class Balance:
    """What the recording's balance weighs: ``outflow`` (everything that has left the funnel) or
    ``plate`` (what stays on the plate; a grain that rolls off its edge is not weighed)."""

    weighs: str = "outflow"
    #: Whether the recording said so (``balance.weighs``) or the default was assumed.
    stated: bool = False


@dataclass(frozen=True)
class Recording:
    """A validated recording.

    Parameters
    ----------
    folder : Path
        Folder holding ``recording.yaml``.
    sample : str
        Sample label.
    grain : GrainDims
        Mean grain size, mm.
    fill_mass_g : float
        Mass poured, g.
    rig : RigSpec
        Funnel rig.
    camera : Camera
        Camera settings.
    photos : tuple of Path
        One photo per repeat (absolute paths).
    discharge : tuple of Path
        Discharge curves, one per repeat, or empty.
    measured_aor_deg : float or None
        AOR the lab reported, degrees.
    thousand_kernel_weight_g : float or None
        Mass of 1000 kernels, g (one kernel's mass in mg); None: not measured.
    gate : Gate
        How the gate opened (unknown by default).
    balance : Balance
        What the balance weighs (everything that left the funnel by default).
    """

    folder: Path
    sample: str
    grain: GrainDims
    fill_mass_g: float
    rig: RigSpec
    camera: Camera
    photos: tuple[Path, ...]
    discharge: tuple[Path, ...]
    measured_aor_deg: float | None
    thousand_kernel_weight_g: float | None = None
    gate: Gate = Gate()
    balance: Balance = Balance()

    @property
    def simulated_gate_opening_s(self) -> float | None:
        """``simulation.gate_opening_s`` for simulating this recording, s: its gate's opening time, or
        None when that is unknown or the time ricecal's own slide gate takes (its runs keep their identity)."""
        own = self.rig.default_gate_opening_s()
        if not self.gate.known or abs(self.gate.opening_s - own) <= 1e-6 * own:
            return None
        return self.gate.opening_s

    @property
    def kernel_mass_mg(self) -> float | None:
        """Mean mass of one kernel, mg (the thousand-kernel weight in g), or None."""
        return self.thousand_kernel_weight_g

    def discharge_curves(self) -> list[pd.DataFrame]:
        """Each discharge CSV as a DataFrame with columns ``t_s`` and ``mass_g``."""
        return [read_discharge_csv(p) for p in self.discharge]


def _num(value: Any, key: str, src: str, lo: float = 0.0, hi: float = math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
        raise ConfigError(key, f"must be a number, got {value!r}", src)
    if not lo < float(value) <= hi:
        raise ConfigError(key, f"must lie in ({lo:g}, {hi:g}], got {value!r}", src)
    return float(value)


def _paths(value: Any, key: str, folder: Path, src: str) -> tuple[Path, ...]:
    if not isinstance(value, list) or not value or not all(isinstance(v, str) and v.strip() for v in value):
        raise ConfigError(key, "must be a non-empty list of file paths relative to recording.yaml", src)
    out = []
    for i, v in enumerate(value):
        p = (folder / v).resolve()
        if not p.is_file():
            raise ConfigError(f"{key}[{i}]", f"file {v} not found in {folder}", src)
        out.append(p)
    return tuple(out)


def read_discharge_csv(path: Path) -> pd.DataFrame:
    """Read a discharge curve (columns ``t_s,mass_g``); cumulative mass must not decrease much."""
    try:
        df = pd.read_csv(path)
    except (OSError, ValueError, pd.errors.ParserError) as err:
        raise InputError(f"{path}: cannot read the discharge CSV ({err}); it needs columns t_s,mass_g") from err
    if not {"t_s", "mass_g"} <= set(df.columns):
        raise InputError(f"{path}: discharge CSV needs columns t_s,mass_g, found {', '.join(map(str, df.columns))}")
    df = df[["t_s", "mass_g"]]
    if len(df) < 2 or not all(pd.api.types.is_numeric_dtype(df[c]) for c in df) or df.isna().any().any():
        raise InputError(f"{path}: discharge CSV must hold at least two rows of numbers in t_s,mass_g")
    t = df["t_s"].to_numpy()
    if np.any(np.diff(t) <= 0):
        raise InputError(f"{path}: t_s must increase row by row")
    return df.reset_index(drop=True)


def load_recording(path: str | Path) -> Recording:
    """Load and validate a recording folder (or its ``recording.yaml``).

    Raises
    ------
    InputError, ConfigError
        Missing folder/file, malformed YAML, unknown key, wrong value, missing photo or
        discharge file, or a recording that contradicts its files; the message names the key.
    """
    p = Path(path)
    yml = p / RECORDING_NAME if p.is_dir() else p
    if not yml.is_file():
        raise InputError(f"{p}: no {RECORDING_NAME} here; a recording folder holds recording.yaml and its photos")
    src = str(yml)
    try:
        data = yaml.safe_load(yml.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as err:
        raise InputError(f"{yml}: malformed recording YAML ({' '.join(str(err).split())[:200]})") from err
    if not isinstance(data, Mapping):
        raise ConfigError("(top level)", "a recording must be a YAML mapping", src)
    for k in data:
        if k not in KEYS:
            raise ConfigError(str(k), f"unknown key; allowed keys are {', '.join(sorted(KEYS))}", src)
    folder = yml.parent.resolve()
    sample = data.get("sample", "rice")
    if not isinstance(sample, str) or not sample.strip():
        raise ConfigError("sample", f"must be a label, got {sample!r}", src)
    if ("grain" in data) == ("grains_csv" in data):
        raise ConfigError("grain", "give exactly one of grain (L/B/T in mm) or grains_csv", src)
    try:
        if "grain" in data:
            g = data["grain"]
            if not isinstance(g, Mapping) or set(g) - {"length_mm", "width_mm", "thickness_mm"}:
                raise ConfigError("grain", "must be {length_mm, width_mm, thickness_mm}", src)
            vals = [_num(g.get(k), f"grain.{k}", src, hi=100.0) for k in ("length_mm", "width_mm", "thickness_mm")]
            grain = GrainDims(*vals)
        else:
            csv = (folder / str(data["grains_csv"])).resolve()
            if not csv.is_file():
                raise ConfigError("grains_csv", f"file {data['grains_csv']} not found in {folder}", src)
            grain = GrainDims.from_csv(csv)
    except ConfigError:
        raise
    except InputError as err:
        raise ConfigError("grain", str(err), src) from err
    fill = _num(data.get("fill_mass_g"), "fill_mass_g", src, hi=10_000.0)
    rig_raw = data.get("rig")
    if not isinstance(rig_raw, Mapping):
        raise ConfigError("rig", "is required: {outlet_diameter_mm, tube_length_mm, outlet_height_mm, ...}", src)
    for k in ("outlet_diameter_mm", "tube_length_mm", "outlet_height_mm"):
        if k not in rig_raw:
            raise ConfigError(f"rig.{k}", "is required", src)
    rig = RigSpec.from_mapping(rig_raw, source=src)
    cam_raw = data.get("camera", {}) or {}
    if not isinstance(cam_raw, Mapping):
        raise ConfigError("camera", "must be a mapping {view, mm_per_px, plate_row_px}", src)
    for k in cam_raw:
        if k not in CAMERA_KEYS:
            raise ConfigError(f"camera.{k}", f"unknown key; allowed: {', '.join(sorted(CAMERA_KEYS))}", src)
    view = cam_raw.get("view", "front")
    if view not in VIEWS:
        raise ConfigError("camera.view", f"must be one of {', '.join(VIEWS)}, got {view!r}", src)
    mmpp = None if cam_raw.get("mm_per_px") is None else _num(cam_raw["mm_per_px"], "camera.mm_per_px", src, hi=100.0)
    row = None if cam_raw.get("plate_row_px") is None else _num(cam_raw["plate_row_px"], "camera.plate_row_px", src,
                                                                lo=-1.0, hi=1e6)
    photos = _paths(data.get("photos"), "photos", folder, src)
    discharge: tuple[Path, ...] = ()
    if data.get("discharge") is not None:
        discharge = _paths(data["discharge"], "discharge", folder, src)
        if len(discharge) != len(photos):
            raise ConfigError("discharge", f"lists {len(discharge)} files for {len(photos)} photos; give one "
                              "discharge curve per repeat (or none)", src)
        for i, d in enumerate(discharge):
            curve = read_discharge_csv(d)
            final = float(curve["mass_g"].iloc[-1])
            if final > 1.05 * fill + 0.5:
                raise ConfigError(f"discharge[{i}]", f"{d.name} ends at {final:.1f} g, more than fill_mass_g "
                                  f"{fill:g} g: the recording contradicts its files", src)
    measured = data.get("measured_aor_deg")
    if measured is not None:
        measured = _num(measured, "measured_aor_deg", src, hi=90.0)
    tkw = data.get("thousand_kernel_weight_g")
    if tkw is not None:
        tkw = _num(tkw, "thousand_kernel_weight_g", src, hi=1000.0)
    return Recording(folder, sample, grain, fill, rig, Camera(view, mmpp, row), photos, discharge, measured, tkw,
                     _gate(data.get("gate"), src), _balance(data.get("balance"), src))


def _balance(raw: Any, src: str) -> Balance:
    """``balance``: absent, or ``{weighs: outflow | plate}``."""
    if raw is None:
        return Balance()
    if not isinstance(raw, Mapping):
        raise ConfigError("balance", f"must be a mapping {{weighs: {' | '.join(WEIGHS)}}}, got {raw!r}", src)
    for k in raw:
        if k not in BALANCE_KEYS:
            raise ConfigError(f"balance.{k}", f"unknown key; allowed: {', '.join(sorted(BALANCE_KEYS))}", src)
    weighs = raw.get("weighs", "outflow")
    if weighs not in WEIGHS:
        raise ConfigError("balance.weighs", f"must be one of {', '.join(WEIGHS)} (outflow: everything that left "
                          "the funnel; plate: what stays on the plate), got {weighs!r}", src)
    return Balance(weighs, stated="weighs" in raw)


def _gate(raw: Any, src: str) -> Gate:
    """``gate``: absent or ``unknown``, or ``{opening_s: s}``."""
    if raw is None or raw == "unknown":
        return Gate()
    if not isinstance(raw, Mapping):
        raise ConfigError("gate", f"must be unknown or {{opening_s: seconds}}, got {raw!r}", src)
    for k in raw:
        if k not in GATE_KEYS:
            raise ConfigError(f"gate.{k}", f"unknown key; allowed: {', '.join(sorted(GATE_KEYS))} (the time from "
                              "the gate's first movement until the outlet is fully open), or gate: unknown", src)
    if "opening_s" not in raw:
        raise ConfigError("gate.opening_s", "is required in a gate mapping (or write gate: unknown)", src)
    return Gate(_num(raw["opening_s"], "gate.opening_s", src, hi=10.0))
