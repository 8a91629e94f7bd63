"""The ``campaign:`` mapping of a design YAML: validated into a frozen :class:`CampaignSpec`.

The schema is documented in :mod:`ricecal.calibrate.chain` (module docstring) and in the comments of
``campaigns/hwr.yaml``. Every error is a :class:`~ricecal.errors.ConfigError` naming
``campaign.<key>``; whatever can be checked before any run (ranges, PB size, the explicit
steepest-ascent path, CCD settings, verification seeds) is checked here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ricecal.sim.deck import TEMPLATE_DIR, TEMPLATE_NAME
from ricecal.calibrate.analysis import CENTRE_RULES
from ricecal.calibrate.targets import note_targets, parse_targets
from ricecal.calibrate.doe import (PAPER_FACTORS, Factor, central_composite, path_value, plackett_burman,
                                  verification_design)
from ricecal.errors import ConfigError, InputError
from ricecal.model.factors import FACTOR_BY_KEY, FACTOR_BY_SYMBOL, Factors
from ricecal.model.keys import REQUIRED, check_mapping, check_name, check_number, check_option, note

#: A factor named by key (rolling_rr) or by the paper's symbol (X6).
KEYS_AND_SYMBOLS = (*FACTOR_BY_KEY, *FACTOR_BY_SYMBOL)

#: Smallest Young's modulus LIGGGHTS 3.8 accepts in SI units without ``soft_particles yes``, Pa.
MIN_YOUNGS_PA = 5e6


@dataclass(frozen=True)
class CampaignSpec:
    """The validated ``campaign:`` mapping (see the module docstring)."""

    target: float
    screen: tuple[Factor, ...]
    pb_runs: int = 20
    pb_generator: str = "cyclic"
    alpha: float = 0.05
    top_k: int | None = None
    min_factors: int = 2
    max_factors: int = 3
    significant: tuple[str, ...] | None = None
    steps: int = 6
    extend: int = 6
    centre: str | int = "least_error"
    start: dict = field(default_factory=dict)
    step: dict = field(default_factory=dict)
    base_factor: str | None = None
    base_step: float | None = None
    ccd_alpha: Any = 0.5
    ccd_center: Any = 5
    ccd_face: str = "circumscribed"
    closest_to: dict = field(default_factory=dict)
    solve_for: str | None = None
    replicates: int = 3
    ver_seeds: tuple[int, ...] | None = None
    refine: int = 0
    #: Replicates the verification may grow to while its interval of the mean straddles the criterion's
    #: edge (None: ``replicates``, no seed added).
    max_replicates: int | None = None
    #: Stop adding seeds once the chance that those left settle the interval falls below this
    #: (:func:`~ricecal.calibrate.verdict.settle_chance`); 0: add them up to ``max_replicates``.
    futility: float = 0.05
    jam_retry_taps: int | None = 10
    retry_failed: bool = False
    retry_unstable: bool = True
    strategy: str = "chain"
    adaptive: "AdaptiveSpec | None" = None
    response: str = "aor_multiview_deg"
    folder: str = "campaign"
    #: The lab's measurements (:mod:`ricecal.calibrate.targets`), the AOR's first; empty: the AOR
    #: alone (``target_aor_deg``), today's chain.
    targets: tuple = ()

    @property
    def joint(self) -> bool:
        """Whether the target stage solves several targets jointly (:mod:`ricecal.calibrate.joint`)."""
        return len(self.targets) > 1


#: Seeds a verification adds at a time while its interval straddles the criterion's edge
#: (``campaign.verification.max_replicates``); fixed, so that where it stops does not depend on the machine.
ADD_REPLICATES = 2

#: Result keys a campaign may calibrate against (``campaign.response``).
AOR_RESPONSES = {"aor_multiview_deg": "the front photograph's flank fit from post.views camera azimuths over 180 deg, "
                                      "averaged (the lab's one photograph, with the camera's place averaged out)",
                 "aor_deg": "front silhouette, mean of the left and right flanks (as one photograph)",
                 "aor_azimuthal_deg": "azimuth-averaged profile (as photographs from every side)"}
#: The response a campaign calibrates unless ``campaign.response`` says otherwise.
DEFAULT_RESPONSE = "aor_multiview_deg"


#: Result keys an adaptive campaign may use as its second response, with their units.
SECOND_RESPONSES = {"discharge_rate_g_s": "g/s", "discharge_end_s": "s", "pile_height_mm": "mm",
                    "base_radius_mm": "mm"}
STRATEGIES = ("chain", "adaptive", "both")


@dataclass(frozen=True)
class AdaptiveSpec:
    """The validated ``campaign.adaptive`` mapping (see :mod:`ricecal.calibrate.adaptive`).

    Parameters
    ----------
    factors : tuple of Factor
        Searched factors and their box (natural values at coded -1/+1).
    second : str or None
        Result key of the second response (one of :data:`SECOND_RESPONSES`); ``None``: AOR only,
        and the answer is the point of the AOR curve nearest ``campaign.choose.closest_to``.
    second_target : float or None
        Its measured value, in the units of :data:`SECOND_RESPONSES`.
    second_tol_pct : float
        Tolerance of the second response, % of its target.
    tol_pct : float
        AOR tolerance, % of the target AOR (the paper's 3 %).
    budget : int
        Simulations allowed, verification included.
    initial : int
        Points of the space-filling start.
    seed : int
        Seed of the start design and of the surrogate fits.
    noise_sd_aor, noise_sd_second : float or None
        Known seed scatter (sd of one run) of the AOR (deg) and of the second response;
        ``None``: the surrogates fit it.
    after_screening : bool
        The searched factors were chosen from this campaign's Plackett-Burman screening: the
        comparison with the chain counts the screening's runs for both strategies.
    replicate : bool or "auto"
        Run an already simulated best point again with a new seed instead of exploring
        (:func:`ricecal.calibrate.adaptive.replicates`; ``"auto"``: when one run's seed scatter
        exceeds the tolerance). Off by default: ``ricecal bench-adaptive`` measured no gain.
    """

    factors: tuple
    second: str | None = None
    second_target: float | None = None
    second_tol_pct: float = 5.0
    tol_pct: float = 3.0
    budget: int = 15
    initial: int = 6
    seed: int = 0
    noise_sd_aor: float | None = None
    noise_sd_second: float | None = None
    after_screening: bool = False
    replicate: bool | str = False


def _flag(mapping: dict, key: str, default: bool, where: str, source) -> bool:
    """``mapping[key]`` as a YAML boolean (``default`` if absent), or a ConfigError naming ``where``."""
    v = mapping.get(key, default)
    if not isinstance(v, bool):
        raise ConfigError(where, f"must be true or false, got {v!r}", source)
    return v


def parse_adaptive(raw: Any, n_replicates: int, n_seeds: int, source) -> AdaptiveSpec:
    """Validate ``campaign.adaptive``; errors name ``campaign.adaptive.<key>``."""
    note("campaign.adaptive.factors", "factors", default="{friction_rr: null, rolling_rr: null}",
         note="{factor: [low, high] or null (its Table 3 range)}, or a list of factors; 1 to 4 factors")
    note("campaign.adaptive.second_response", "mapping", default=None,
         note="without it the search finds the point of the AOR curve that campaign.choose.closest_to names")
    note("campaign.adaptive.second_response.key", "choice", default=REQUIRED, choices=SECOND_RESPONSES)
    note("campaign.adaptive.noise_sd", "factors", default=None,
         note="{aor_deg: sd, <second_response.key>: sd}: one run's seed scatter of each response")
    note("campaign.adaptive.initial", "integer", default="2 x (number of factors) + 2", lo=3, hi=100)
    a = check_mapping(raw, "campaign.adaptive", {"factors", "second_response", "tolerance_pct", "budget", "initial",
                                        "seed", "noise_sd", "after_screening", "replicate"}, source)
    note("campaign.adaptive.replicate", "choice", default=False, choices=("auto", True, False),
         note="run the surrogate's best point again with a new seed when it was simulated already, instead "
              "of exploring; auto: when one run's seed scatter (noise_sd, or as fitted) exceeds the tolerance")
    note("campaign.adaptive.after_screening", "boolean", default=False,
         note="the factors come from this campaign's screening: its runs count for the adaptive search too")
    fs = factor_ranges(a.get("factors", {"friction_rr": None, "rolling_rr": None}), "campaign.adaptive.factors",
                       source)
    if not 1 <= len(fs) <= 4:
        raise ConfigError("campaign.adaptive.factors", f"search 1 to 4 factors, got {len(fs)}", source)
    order = {f.key: i for i, f in enumerate(PAPER_FACTORS)}
    fs.sort(key=lambda f: order[f.key])
    sr = check_mapping(a.get("second_response"), "campaign.adaptive.second_response", {"key", "target", "tolerance_pct"},
              source)
    if sr and ("key" not in sr or "target" not in sr):
        raise ConfigError("campaign.adaptive.second_response", "needs key and target (key: one of "
                          f"{', '.join(SECOND_RESPONSES)}); leave it out to search for the point of the AOR "
                          "curve that campaign.choose.closest_to names", source)
    if sr and sr["key"] not in SECOND_RESPONSES:
        raise ConfigError("campaign.adaptive.second_response.key", f"unknown response {sr['key']!r}; use one of "
                          f"{', '.join(SECOND_RESPONSES)}", source)
    kw = {"factors": tuple(fs),
          "tol_pct": check_option(a, "tolerance_pct", 3.0, "campaign.adaptive.tolerance_pct", source, 0.1, 50.0),
          "seed": check_option(a, "seed", 0, "campaign.adaptive.seed", source, 0, 2 ** 31, integer=True)}
    if sr:
        kw.update(second=sr["key"],
                  second_target=check_number(sr["target"], "campaign.adaptive.second_response.target", source, 1e-9),
                  second_tol_pct=check_option(sr, "tolerance_pct", 5.0, "campaign.adaptive.second_response.tolerance_pct",
                                      source, 0.1, 50.0))
    ns = check_mapping(a.get("noise_sd"), "campaign.adaptive.noise_sd", {"aor_deg", *([sr["key"]] if sr else [])}, source)
    kw["noise_sd_aor"] = (None if ns.get("aor_deg") is None
                          else check_number(ns["aor_deg"], "campaign.adaptive.noise_sd.aor_deg", source, 1e-9))
    if sr:
        kw["noise_sd_second"] = (None if ns.get(sr["key"]) is None
                                 else check_number(ns[sr["key"]], f"campaign.adaptive.noise_sd.{sr['key']}", source, 1e-9))
    kw["initial"] = check_number(a.get("initial", 2 * len(fs) + 2), "campaign.adaptive.initial", source, 3, 100, True)
    kw["budget"] = check_option(a, "budget", 15, "campaign.adaptive.budget", source, 3, 1000, True)
    kw["after_screening"] = _flag(a, "after_screening", False, "campaign.adaptive.after_screening", source)
    kw["replicate"] = a.get("replicate", False)
    if not (kw["replicate"] == "auto" or isinstance(kw["replicate"], bool)):
        raise ConfigError("campaign.adaptive.replicate", f"must be auto, true or false, got {kw['replicate']!r}",
                          source)
    need = kw["initial"] * n_seeds + n_replicates
    if kw["budget"] < need:
        raise ConfigError("campaign.adaptive.budget", f"{kw['budget']} simulations cannot hold the start "
                          f"({kw['initial']} points x {n_seeds} seed(s)) and the {n_replicates} verification "
                          f"runs; raise it to >= {need} or lower campaign.adaptive.initial", source)
    return AdaptiveSpec(**kw)


# ---------------------------------------------------------------- schema
def factor_ranges(raw: Any, where: str, source) -> list[Factor]:
    """Factors with their searched ranges: ``{key: [low, high] or null}`` or a list of keys.

    ``null`` (or a listed key) keeps the Table 3 range; a range must lie inside the factor's
    physical limits with low < high. Errors name ``<where>.<key>``. Order as given.
    """
    if isinstance(raw, list):
        raw = {k: None for k in raw}
    fs = []
    for k, v in check_mapping(raw, where, None, source).items():
        w = f"{where}.{k}"
        base = next(f for f in PAPER_FACTORS if f.key == _key(k, w, source))
        if v is None:
            fs.append(base)
            continue
        if not isinstance(v, (list, tuple)) or len(v) != 2:
            raise ConfigError(w, f"must be [low, high] or null (Table 3 range), got {v!r}", source)
        lo, hi = (check_number(x, w, source) for x in v)
        for x in (lo, hi):
            try:
                FACTOR_BY_KEY[base.key].check(x, w)
            except ConfigError as err:
                raise ConfigError(w, err.problem, source) from None
        if not lo < hi:
            raise ConfigError(w, f"needs low < high, got {v!r}", source)
        fs.append(base.with_levels(lo, hi))
    return fs


def _key(name: Any, where: str, source) -> str:
    info = FACTOR_BY_KEY.get(str(name)) or FACTOR_BY_SYMBOL.get(str(name))
    if info is None:
        raise ConfigError(where, f"unknown factor {name!r}; use X1..X9 or {', '.join(FACTOR_BY_KEY)}", source)
    return info.key


def _values(raw: Any, where: str, source) -> dict[str, float]:
    out = {}
    for k, v in check_mapping(raw, where, None, source).items():
        key = _key(k, f"{where}.{k}", source)
        out[key] = check_number(v, f"{where}.{k}", source)
    return out


def parse_campaign(raw: Any, source: str | None = None, n_seeds: int = 1) -> CampaignSpec:
    """Validate the ``campaign:`` mapping; errors name ``campaign.<key>``.

    ``n_seeds`` is the number of the design's ``seeds`` (simulations per design point),
    which the adaptive budget check needs.
    """
    top = check_mapping(raw, "campaign", {"target_aor_deg", "screening", "steepest_ascent", "ccd", "choose",
                                 "verification", "jam_retry", "retry_failed", "retry_unstable", "strategy", "adaptive", "response",
                                 "folder", "targets"},
               source)
    note("campaign.target_aor_deg", "number", default="required unless campaign.targets gives aor_deg", lo=1.0,
         hi=89.0)
    note("campaign.screening.ranges", "factors", default="Table 3",
         note="{factor: [low, high]}: the -1/+1 levels, inside the factor's physical range")
    note("campaign.screening.factors", "list", item="factor", default="all nine", note="at least 2; keys or X1..X9")
    note("campaign.screening.generator", "choice", default="cyclic for 4, 8, 12, 20 or 24 runs, else pyDOE3",
         choices=("cyclic", "pyDOE3"))
    note("campaign.screening.significant", "list", item="factor", default=None,
         note="fix the factors that go on (at least 2, all screened); the PB is still run and reported")
    for k in ("start", "step"):
        note(f"campaign.steepest_ascent.{k}", "factors", default="derived from the PB effects",
             note="{factor: value}, natural units" + ("; the path's first point" if k == "start" else
                                                      "; the change per step"))
    note("campaign.steepest_ascent.extend", "integer", default=6, lo=0, hi=50,
         note="steps the path may be continued by (two at a time) while its end is the closest to the target; "
              "0: the paper's fixed path")
    note("campaign.steepest_ascent.centre", "choice", default="least_error", choices=[*CENTRE_RULES, "<step>"],
         note="the CCD's centre step: least_error, the step of least relative error (the paper's Eq. 6); "
              "monotone, the step nearest where a monotone fit of the path's AOR crosses the target; or a step "
              "number, pinned (e.g. to keep a CCD whose path was measured with another instrument)")
    note("campaign.steepest_ascent.base_step", "number", default="its range / (steps - 1)", lo=1e-12,
         note="with base_factor: the step of that factor, natural units; the others follow the PB effects")
    note("campaign.screening.top_k", "integer", default=None,
         note="from 2 to the number of screened factors: keep the k largest |effect| instead of p < alpha")
    note("campaign.steepest_ascent.base_factor", "choice", default="the factor with the largest |effect|",
         choices=KEYS_AND_SYMBOLS)
    note("campaign.ccd.alpha", "number", default=0.5, lo=0.01, hi=10.0, note="coded units")
    note("campaign.ccd.face", "choice", default="circumscribed", choices=("circumscribed", "inscribed", "faced"))
    note("campaign.choose.closest_to", "factors", default="the design centre",
         note="{factor: value}: pick the solution of model = target nearest these values")
    note("campaign.choose.solve_for", "choice", default="chosen by the solver", choices=KEYS_AND_SYMBOLS,
         note="the factor solved for along the target curve")
    note("campaign.verification.seeds", "list", item="integer", default="primes > 10000",
         note="one per replicate; each round takes a block of max_replicates seeds (or replicates): its "
              "replicates first, then the ones it may add (with refine: (1 + refine) blocks)")
    note("campaign.verification.refine", "integer", default=0, lo=0, hi=5,
         note="rounds of refinement when the verification misses the 3 % criterion (at the chosen point or at "
              "the surface's closest approach), or, with max_replicates, when its 95 % interval still reaches "
              "across an edge of the criterion after the seeds it may add: the verification runs join the quadratic fit, the target is "
              "solved again inside the CCD box by campaign.choose and the new point verified on new seeds; "
              "they stop when the refitted surface does not reach the target (beyond the paper; 0: the "
              "paper's chain)")
    note("campaign.jam_retry", "mapping", default="{max_taps: 10}", note="false: no retry")
    note("campaign.retry_failed", "boolean", default=False)
    note("campaign.retry_unstable", "boolean", default=True,
         note="a run that blew up is run once more at half its time step (its own state point)")
    note("campaign.response", "choice", default=DEFAULT_RESPONSE, choices=AOR_RESPONSES,
         note="a run measured before the multi-view AOR existed, with no kept pile, counts with its front view "
              "(the stage tables say which)")
    note("campaign.strategy", "choice", default="chain", choices=STRATEGIES)
    note("campaign.folder", "name", default="campaign",
         note="the folder under output that holds the campaign's tables, figures and report; two campaign "
              "files that share a run store (output) need their own")
    note_targets()
    response = top.get("response", DEFAULT_RESPONSE)
    if response not in AOR_RESPONSES:
        raise ConfigError("campaign.response", f"must be one of {', '.join(AOR_RESPONSES)}, got {response!r}",
                          source)
    targets = parse_targets(top["targets"], response, source) if top.get("targets") is not None else ()
    if "target_aor_deg" not in top and not targets:
        raise ConfigError("campaign.target_aor_deg", "is required: the physical angle of repose, deg (or "
                          "campaign.targets with aor_deg)", source)
    kw: dict[str, Any] = {"target": check_number(top["target_aor_deg"], "campaign.target_aor_deg", source, 1.0, 89.0)
                          if "target_aor_deg" in top else targets[0].value, "targets": targets}
    if targets and not math.isclose(kw["target"], targets[0].value, rel_tol=1e-9, abs_tol=1e-9):
        raise ConfigError("campaign.target_aor_deg", f"{kw['target']:g} deg, but campaign.targets.aor_deg gives "
                          f"{targets[0].value:.4g} deg; give one of them", source)
    if len(targets) > 1:
        if top.get("strategy", "chain") != "chain":
            raise ConfigError("campaign.strategy", "several campaign.targets are solved by the chain's CCD; the "
                              "adaptive search has its own second response (campaign.adaptive.second_response): "
                              "use strategy: chain", source)
        if isinstance(top.get("verification"), dict) and top["verification"].get("refine"):
            raise ConfigError("campaign.verification.refine", "refines the AOR's surface alone; with several "
                              "campaign.targets leave it out (the report shows every target's verification)", source)
    s = check_mapping(top.get("screening"), "campaign.screening", {"runs", "generator", "factors", "ranges", "alpha", "top_k",
             "min_factors", "max_factors", "significant"}, source)
    ranges = {}
    for k, v in check_mapping(s.get("ranges"), "campaign.screening.ranges", None, source).items():
        w = f"campaign.screening.ranges.{k}"
        if not isinstance(v, (list, tuple)) or len(v) != 2:
            raise ConfigError(w, f"must be [low, high], got {v!r}", source)
        lo, hi = (check_number(x, w, source) for x in v)
        key = _key(k, w, source)
        for x in (lo, hi):
            try:
                FACTOR_BY_KEY[key].check(x, w)
            except ConfigError as err:
                raise ConfigError(w, err.problem, source) from None
        if not lo < hi:
            raise ConfigError(w, f"needs low < high, got {v!r}", source)
        ranges[key] = (lo, hi)
    names = s.get("factors")
    if names is None:
        keys = [f.key for f in PAPER_FACTORS]
    elif not isinstance(names, list) or len(names) < 2:
        raise ConfigError("campaign.screening.factors", f"must be a list of >= 2 factors, got {names!r}", source)
    else:
        keys = [_key(n, "campaign.screening.factors", source) for n in names]
    extra = sorted(set(ranges) - set(keys))
    if extra:
        raise ConfigError("campaign.screening.ranges", f"{extra} are not screened (campaign.screening.factors)", source)
    keys = [f.key for f in PAPER_FACTORS if f.key in keys]
    kw["screen"] = tuple(f.with_levels(*ranges[f.key]) if f.key in ranges else f for f in PAPER_FACTORS if f.key in keys)
    kw["pb_runs"] = check_option(s, "runs", 20, "campaign.screening.runs", source, 4, 96, integer=True)
    kw["pb_generator"] = s.get("generator", "cyclic" if kw["pb_runs"] in (4, 8, 12, 20, 24) else "pyDOE3")
    if kw["pb_generator"] not in ("cyclic", "pyDOE3"):
        raise ConfigError("campaign.screening.generator", f"must be cyclic or pyDOE3, got {kw['pb_generator']!r}",
                          source)
    if kw["pb_runs"] < len(keys) + 2:
        raise ConfigError("campaign.screening.runs", f"{kw['pb_runs']} runs leave no residual df for "
                          f"{len(keys)} factors; need >= {len(keys) + 2}", source)
    try:
        plackett_burman(kw["screen"], kw["pb_runs"], kw["pb_generator"])
    except InputError as err:
        raise ConfigError("campaign.screening.runs", str(err), source) from None
    kw["alpha"] = check_option(s, "alpha", 0.05, "campaign.screening.alpha", source, 1e-6, 0.5)
    if "top_k" in s:
        kw["top_k"] = check_option(s, "top_k", None, "campaign.screening.top_k", source, 2, len(keys), integer=True,
                           bounds="from 2 to the number of screened factors; instead of alpha")
    kw["min_factors"] = check_option(s, "min_factors", 2, "campaign.screening.min_factors", source, 2, len(keys), True,
                             bounds="from 2 to the number of screened factors")
    kw["max_factors"] = check_option(s, "max_factors", 3, "campaign.screening.max_factors", source, kw["min_factors"],
                             len(keys), True, bounds="from min_factors to the number of screened factors")
    if "significant" in s:
        sig = s["significant"]
        if not isinstance(sig, list) or len(sig) < 2:
            raise ConfigError("campaign.screening.significant", "must list >= 2 factors", source)
        kw["significant"] = tuple(_key(n, "campaign.screening.significant", source) for n in sig)
        if set(kw["significant"]) - set(keys):
            raise ConfigError("campaign.screening.significant", "names a factor that is not screened", source)
    a = check_mapping(top.get("steepest_ascent"), "campaign.steepest_ascent", {"steps", "extend", "start", "step",
             "base_factor", "base_step", "centre"}, source)
    kw["steps"] = check_option(a, "steps", 6, "campaign.steepest_ascent.steps", source, 3, 50, integer=True)
    kw["extend"] = check_option(a, "extend", 6, "campaign.steepest_ascent.extend", source, 0, 50, integer=True)
    kw["centre"] = a.get("centre", "least_error")
    pinned = isinstance(kw["centre"], int) and not isinstance(kw["centre"], bool)
    if pinned and not 1 <= kw["centre"] <= kw["steps"] + kw["extend"]:
        raise ConfigError("campaign.steepest_ascent.centre", f"step {kw['centre']} is not on the path (steps 1 to "
                          f"{kw['steps']}, up to {kw['steps'] + kw['extend']} extended)", source)
    if not pinned and kw["centre"] not in CENTRE_RULES:
        raise ConfigError("campaign.steepest_ascent.centre", f"is {kw['centre']!r}: use one of "
                          f"{', '.join(CENTRE_RULES)}, or a step number", source)
    kw["start"] = _values(a.get("start"), "campaign.steepest_ascent.start", source)
    kw["step"] = _values(a.get("step"), "campaign.steepest_ascent.step", source)
    if set(kw["start"]) - set(kw["step"]) and kw["step"]:
        raise ConfigError("campaign.steepest_ascent.start", "names a factor that step does not", source)
    for k, d in kw["step"].items():
        for i in (1, kw["steps"]):
            v = float(path_value(kw["start"].get(k, _level(kw["screen"], k, d)), d, i))
            try:
                FACTOR_BY_KEY[k].check(v, f"campaign.steepest_ascent.step.{k}")
            except ConfigError as err:
                raise ConfigError(err.key, f"the path reaches {v:g} at step {i}: {err.problem}", source) from None
    if "base_factor" in a:
        kw["base_factor"] = _key(a["base_factor"], "campaign.steepest_ascent.base_factor", source)
    if "base_step" in a:
        kw["base_step"] = check_number(a["base_step"], "campaign.steepest_ascent.base_step", source, 1e-12)
    c = check_mapping(top.get("ccd"), "campaign.ccd", {"alpha", "center", "face"}, source)
    kw.update(ccd_alpha=check_option(c, "alpha", 0.5, "campaign.ccd.alpha", source, 0.01, 10.0),
              ccd_center=check_option(c, "center", 5, "campaign.ccd.center", source, 0, 50, integer=True),
              ccd_face=c.get("face", "circumscribed"))
    try:
        central_composite({"friction_rr": (0.5, 0.6), "rolling_rr": (0.01, 0.03)}, kw["ccd_alpha"], kw["ccd_face"],
                          kw["ccd_center"])
    except (InputError, TypeError, ValueError) as err:
        raise ConfigError("campaign.ccd", str(err), source) from None
    ch = check_mapping(top.get("choose"), "campaign.choose", {"closest_to", "solve_for"}, source)
    kw["closest_to"] = _values(ch.get("closest_to"), "campaign.choose.closest_to", source)
    if "solve_for" in ch:
        kw["solve_for"] = FACTOR_BY_KEY[_key(ch["solve_for"], "campaign.choose.solve_for", source)].symbol
    note("campaign.verification.max_replicates", "integer", default="replicates (no seed added)", lo=1, hi=50,
         note="while the 95 % interval of the verification mean reaches across an edge of the 3 % criterion, "
              f"add {ADD_REPLICATES} seeds at a time up to this many replicates (the report says how many it took)")
    v = check_mapping(top.get("verification"), "campaign.verification", {"replicates", "seeds", "refine",
                                                                           "max_replicates", "futility"}, source)
    kw["replicates"] = check_option(v, "replicates", 3, "campaign.verification.replicates", source, 1, 50, integer=True)
    kw["refine"] = check_option(v, "refine", 0, "campaign.verification.refine", source, 0, 5, integer=True)
    if "max_replicates" in v:
        kw["max_replicates"] = check_option(v, "max_replicates", kw["replicates"],
                                            "campaign.verification.max_replicates", source, kw["replicates"], 50,
                                            integer=True, bounds="[replicates, 50]")
    note("campaign.verification.futility", "number", default=0.05, lo=0.0, hi=0.5,
         note="with max_replicates: stop adding seeds once the chance that the seeds left settle the 95 % interval "
              "(the predictive probability given the runs so far) falls below this; the round then counts as "
              "unsettled (refined where refine allows); 0: add seeds up to max_replicates while it is unsettled")
    kw["futility"] = check_option(v, "futility", 0.05, "campaign.verification.futility", source, 0.0, 0.5)
    if "seeds" in v:
        kw["ver_seeds"] = tuple(v["seeds"]) if isinstance(v["seeds"], list) else v["seeds"]
    block = max(kw["replicates"], kw.get("max_replicates") or kw["replicates"])   # plan.round_block, before the spec exists
    try:
        verification_design({}, block * (1 + kw["refine"]), kw.get("ver_seeds"))
    except (InputError, TypeError, ValueError) as err:
        more = (f" (verification.refine {kw['refine']}: {block} seeds a round "
                f"({'max_replicates' if block > kw['replicates'] else 'replicates'}) x {1 + kw['refine']} rounds)"
                if kw["refine"] and "seeds given" in str(err) else "")
        raise ConfigError("campaign.verification.seeds", str(err) + more, source) from None
    jr = top.get("jam_retry", {})
    if jr is False or jr is None:
        kw["jam_retry_taps"] = None
    else:
        jr = check_mapping(jr, "campaign.jam_retry", {"max_taps"}, source)
        kw["jam_retry_taps"] = check_option(jr, "max_taps", 10, "campaign.jam_retry.max_taps", source, 1, 100, True)
    kw["retry_failed"] = _flag(top, "retry_failed", False, "campaign.retry_failed", source)
    kw["retry_unstable"] = _flag(top, "retry_unstable", True, "campaign.retry_unstable", source)
    kw["response"] = response
    kw["strategy"] = top.get("strategy", "chain")
    if kw["strategy"] not in STRATEGIES:
        raise ConfigError("campaign.strategy", f"must be one of {', '.join(STRATEGIES)}, got {kw['strategy']!r}",
                          source)
    if kw["strategy"] != "chain" or "adaptive" in top:
        if "adaptive" not in top:
            raise ConfigError("campaign.adaptive", f"strategy {kw['strategy']} needs the campaign.adaptive "
                              "mapping (adaptive: {} for its defaults; second_response: {key, target} when a "
                              "second response was measured)", source)
        kw["adaptive"] = parse_adaptive(top["adaptive"], kw["replicates"], n_seeds, source)
    kw["folder"] = _folder(top.get("folder", "campaign"), source)
    return CampaignSpec(**kw)


def _folder(raw: Any, source: str | None) -> str:
    """``campaign.folder``: a name (:func:`~ricecal.model.keys.check_name`) that starts with a letter,
    so that it stays one folder under ``output`` (not ``.`` or ``..``)."""
    if isinstance(raw, str) and raw and not raw[0].isalpha():
        raise ConfigError("campaign.folder", f"must start with a letter, got {raw!r}: it is one folder made "
                          "under the design's output", source)
    return check_name(raw, "campaign.folder", source, default="campaign")


def campaign_dir(design) -> Path:
    """Where a design's campaign keeps its tables, figures and report: ``<output>/<campaign.folder>``.

    Parameters
    ----------
    design : Design
        A design; its ``campaign:`` section is validated again here (it is cheap). Without
        one, the default folder ``<output>/campaign``.
    """
    raw = design.extra.get("campaign")
    if raw is None:
        return design.output_dir / CampaignSpec.folder
    return design.output_dir / parse_campaign(raw, design.source, len(design.seeds)).folder


def _level(fs, key: str, step: float) -> float:
    """Default path start: the low end of the factor's range (high end for a negative step)."""
    f = next((f for f in fs if f.key == key), None) or next(f for f in PAPER_FACTORS if f.key == key)
    return f.low if step >= 0 else f.high


def check_engine_limits(f: Factors, stage: str, run: int, source: str | None = None) -> None:
    """Refuse, before any run, a factor set that LIGGGHTS would reject at once.

    LIGGGHTS 3.8 stops with "youngsModulus >= 5e6 required for SI units" unless the deck
    says ``soft_particles yes``; Table 3's low shear modulus (1 MPa) gives E = 2.4-2.6 MPa.
    """
    if f.youngs_modulus_pa >= MIN_YOUNGS_PA or "soft_particles" in (TEMPLATE_DIR / TEMPLATE_NAME).read_text():
        return
    key = "campaign.screening.ranges.X3" if stage == "screening" else "factors.shear_modulus_mpa"
    raise ConfigError(key, f"{stage} run {run}: shear modulus {f.shear_modulus_mpa:g} MPa and Poisson's ratio "
                      f"{f.poisson_ratio:g} give E = {f.youngs_modulus_pa / 1e6:.2f} MPa, below the 5 MPa that "
                      "LIGGGHTS accepts without 'soft_particles yes' in the deck; use a shear modulus >= "
                      f"{MIN_YOUNGS_PA / 2e6 / (1 + f.poisson_ratio):.3g} MPa", source)
