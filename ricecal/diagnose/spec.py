"""The ``diagnose:`` section of a design, validated once at load.

.. code-block:: yaml

    diagnose:
      factors: {friction_rr: [0.4, 0.8], rolling_rr: [0.0, 0.1]}  # calibrated; null: Table 3 range
      responses: [aor_deg, discharge_rate_g_s]   # fitted to the recording by the base calibration
      held_out: [profile]        # never fitted: "profile" (the folded flank profile) and/or scalars
      candidates: [cohesion, plate_friction, wall_friction, polydispersity, broken_grains, finer_clump]
                                 # or a mapping name -> {probe: value}; default: the whole catalogue
      design_seeds: 2            # seeds (the design's first ones) per calibration design point
      probe_seeds: 1             # seeds per candidate probe and modelled setting (the calibrated point has all)
      tie_seeds: 2               # ... raised to this for the candidates one seed cannot tell apart
      alpha: 0.01                # significance of "the residuals exceed the noise"
      bic_margin: 2.0            # a candidate must lower the BIC by this much to be named
      min_share: 0.5             # ... and explain at least this share of the base misfit
      attribute_always: false    # simulate the candidates' signatures even when residuals are noise
      via: photo                 # measure simulated piles as the camera sees them, or from the dump
      views: 1                   # camera azimuths over 180 deg each simulated pile is seen from
      model_steps: 2             # simulations of the recalibrated model (a secant update between them)
      detection_from: ../../docs/diagnose/null/diagnosis.json
                                 # where no candidate is probed, what this rig can see is taken from
                                 # this diagnosis of the same design with every candidate probed

The design's ``seeds`` (at least 2) are the simulation repeats of the calibrated point, of each
candidate's signature and of the recalibrated model. A probe and a modelled setting run at
``probe_seeds`` of them; when the simulated candidates are left tied, each tied candidate's best
setting is simulated again at ``tie_seeds`` (the first seed's run is reused) and judged again.
With ``views`` above 1 every simulated pile is measured from that many camera azimuths over
180° (each as ``via`` measures the front view) and a seed's pile observables are the means over
its views: the expectation of a lab photograph taken from anywhere round the pile, with the
camera's share of the scatter averaged out of the simulations (the recording's photographs keep
it; :func:`~ricecal.diagnose.attribution.view_share`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from ricecal.calibrate.spec import factor_ranges
from ricecal.model.keys import check_mapping, check_number, check_option, note
from ricecal.diagnose.candidates import CATALOGUE
from ricecal.calibrate.doe import Factor
from ricecal.errors import ConfigError
from ricecal.diagnose.observables import DISCHARGE_KEYS
from ricecal.diagnose.simrun import VIA

#: Scalar observables diagnose compares (AOR left/right are inside aor_deg's average).
DIAG_KEYS = ("aor_deg", "pile_height_mm", "base_radius_mm", "apex_excess_mm", "apex_curvature_per_mm",
             "toe_share") + DISCHARGE_KEYS
PROFILE = "profile"
KEYS = {"factors", "responses", "held_out", "candidates", "design_seeds", "probe_seeds", "tie_seeds", "views",
        "alpha", "bic_margin", "min_share", "attribute_always", "via", "model_steps", "instrument",
        "detection_from"}
#: ``diagnose.instrument``: add the measured photo-versus-silhouette disagreement to every standard
#: error (:mod:`ricecal.diagnose.instrument`), or only the repeats' scatter and the resolution.
INSTRUMENTS = ("measured", "none")


@dataclass(frozen=True)
class DiagnoseSpec:
    """Validated ``diagnose:`` settings (see the module docstring)."""

    factors: tuple[Factor, ...]
    responses: tuple[str, ...]
    held_out: tuple[str, ...]
    candidates: tuple[tuple[str, float | None], ...]
    design_seeds: int = 2
    alpha: float = 0.01
    bic_margin: float = 2.0
    min_share: float = 0.5
    attribute_always: bool = False
    via: str = "photo"
    model_steps: int = 2
    instrument: str = "measured"
    probe_seeds: int = 1
    tie_seeds: int = 2
    views: int = 1
    #: A diagnosis.json of the same design and rig with every candidate probed (path resolved against
    #: the design file's folder): its detection limits stand in where this diagnosis probes nothing.
    detection_from: Path | None = None


def _factors(raw: Any, source) -> tuple[Factor, ...]:
    fs = factor_ranges({"friction_rr": None, "rolling_rr": None} if raw is None else raw, "diagnose.factors", source)
    if not 1 <= len(fs) <= 3:
        raise ConfigError("diagnose.factors", f"calibrate 1 to 3 factors, got {len(fs)}", source)
    return tuple(fs)


def _names(raw: Any, where: str, allowed, source) -> tuple[str, ...]:
    if isinstance(raw, str):
        raw = [raw]
    if not isinstance(raw, (list, tuple)) or not raw:
        raise ConfigError(where, f"must be a list of names, got {raw!r}", source)
    out = []
    for name in raw:
        if name not in allowed:
            raise ConfigError(where, f"unknown name {name!r}; use one of {', '.join(allowed)}", source)
        if name in out:
            raise ConfigError(where, f"{name!r} is listed twice", source)
        out.append(name)
    return tuple(out)


def _candidates(raw: Any, source) -> tuple[tuple[str, float | None], ...]:
    if raw is None:
        return tuple((n, None) for n in CATALOGUE)
    if isinstance(raw, Mapping):
        out = []
        for name, opts in raw.items():
            w = f"diagnose.candidates.{name}"
            if name not in CATALOGUE:
                raise ConfigError(w, f"unknown candidate; the catalogue has {', '.join(CATALOGUE)}", source)
            o = check_mapping(opts or {}, w, {"probe"}, source)
            out.append((name, None if o.get("probe") is None else check_number(o["probe"], f"{w}.probe", source)))
        if not out:
            raise ConfigError("diagnose.candidates", "lists no candidate", source)
        return tuple(out)
    return tuple((n, None) for n in _names(raw, "diagnose.candidates", tuple(CATALOGUE), source))


def parse_diagnose(raw: Any, source: str | None, n_seeds: int) -> DiagnoseSpec:
    """Validate a design's ``diagnose:`` mapping (``None``: all defaults).

    Parameters
    ----------
    raw : mapping or None
        The YAML section.
    source : str or None
        The design file, for messages.
    n_seeds : int
        Number of the design's seeds.

    Raises
    ------
    ConfigError
        An unknown key or a bad value, named ``diagnose.<key>``.
    """
    d = check_mapping(raw or {}, "diagnose", KEYS, source)
    note("diagnose.factors", "factors", default="{friction_rr: null, rolling_rr: null}",
         note="{factor: [low, high] or null (its Table 3 range)}; 1 to 3 factors, calibrated to the recording")
    note("diagnose.responses", "list", item="choice", choices=DIAG_KEYS, default=["aor_deg", "discharge_rate_g_s"],
         note="fitted observables; at least as many as factors")
    note("diagnose.held_out", "list", item="choice", choices=(PROFILE,) + DIAG_KEYS, default=[PROFILE],
         note="observables never fitted, judged after")
    note("diagnose.candidates", "list", item="choice", choices=tuple(CATALOGUE), default="the whole catalogue",
         note="or a mapping {candidate: {probe: value}}")
    note("diagnose.attribute_always", "boolean", default=False)
    note("diagnose.via", "choice", choices=VIA, default="photo")
    note("diagnose.detection_from", "path", default=None,
         note="a diagnosis.json of this design with every candidate probed (e.g. its null case with "
              "--probe-all): where no candidate is probed, the verdict says what the rig cannot rule out from it")
    note("diagnose.instrument", "choice", choices=INSTRUMENTS, default="measured",
         note="measured: each standard error includes how far a photo and a silhouette of one pile disagree")
    if n_seeds < 2:
        raise ConfigError("seeds", "diagnose needs at least 2 seeds: the simulated observables' scatter is "
                          "measured from them", source)
    factors = _factors(d.get("factors"), source)
    responses = _names(d.get("responses", ["aor_deg", "discharge_rate_g_s"]), "diagnose.responses", DIAG_KEYS,
                       source)
    if len(responses) < len(factors):
        raise ConfigError("diagnose.responses", f"{len(factors)} calibrated factors need at least as many "
                          f"responses, got {len(responses)}", source)
    held = _names(d.get("held_out", [PROFILE]), "diagnose.held_out", (PROFILE,) + DIAG_KEYS, source)
    if set(held) & set(responses):
        raise ConfigError("diagnose.held_out", f"{sorted(set(held) & set(responses))} are fitted responses; "
                          "an observable cannot be both fitted and held out", source)
    ds = int(check_option(d, "design_seeds", 2, "diagnose.design_seeds", source, lo=1, hi=n_seeds, integer=True,
                  bounds="from 1 to the number of seeds"))
    ps = int(check_option(d, "probe_seeds", 1, "diagnose.probe_seeds", source, lo=1, hi=n_seeds, integer=True,
                  bounds="from 1 to the number of seeds"))
    ts = int(check_option(d, "tie_seeds", max(ps, min(2, n_seeds)), "diagnose.tie_seeds", source, lo=ps, hi=n_seeds,
                          integer=True, bounds="from diagnose.probe_seeds to the number of seeds"))
    views = int(check_option(d, "views", 1, "diagnose.views", source, lo=1, hi=36, integer=True))
    alpha = check_option(d, "alpha", 0.01, "diagnose.alpha", source, lo=1e-6, hi=0.5)
    bic = check_option(d, "bic_margin", 2.0, "diagnose.bic_margin", source, lo=0.0, hi=100.0)
    share = check_option(d, "min_share", 0.5, "diagnose.min_share", source, lo=0.0, hi=1.0)
    always = d.get("attribute_always", False)
    if not isinstance(always, bool):
        raise ConfigError("diagnose.attribute_always", f"must be true or false, got {always!r}", source)
    via = d.get("via", "photo")
    if via not in VIA:
        raise ConfigError("diagnose.via", f"must be one of {', '.join(VIA)}, got {via!r}", source)
    if not math.isfinite(alpha):
        raise ConfigError("diagnose.alpha", "must be finite", source)
    steps = int(check_option(d, "model_steps", 2, "diagnose.model_steps", source, lo=1, hi=5, integer=True))
    instrument = d.get("instrument", "measured")
    if instrument not in INSTRUMENTS:
        raise ConfigError("diagnose.instrument", f"must be one of {', '.join(INSTRUMENTS)}, got {instrument!r}",
                          source)
    det = d.get("detection_from")
    if det is not None and (not isinstance(det, str) or not det.strip()):
        raise ConfigError("diagnose.detection_from", f"must be a path to a diagnosis.json, got {det!r}", source)
    det_path = None if det is None else (Path(source).parent if source else Path.cwd()) / det
    return DiagnoseSpec(factors, responses, held, _candidates(d.get("candidates"), source), ds, alpha, bic,
                        share, always, via, steps, instrument, ps, ts, views, det_path)
