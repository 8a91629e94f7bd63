"""ricecal (LIGGGHTS) against the paper's own EDEM angles of repose (issue #8).

The paper publishes the AOR of its six steepest-ascent settings (Table 6, one EDEM run
each) and of its verification (three replicates per variety at the calibrated point). This
module collects ricecal's results for campaign files that run those settings
(``campaigns/paper/*.yaml``), and builds one row per setting and model variant: the paper's
AOR, ricecal's seed mean and spread, jams and taps, the difference. A run without a result
is a ``not run`` row, never a number, so a partial campaign gives an honest table. The trend
along Table 6 is judged in :mod:`ricecal.paper_trend`.

Pure functions build the tables; :func:`write_outputs` writes CSV, markdown and a plot
(:mod:`ricecal.paper_plot`).
"""

from __future__ import annotations

import logging
import math
import tempfile
from importlib import resources
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

from .config import Design
from .errors import InputError, RicecalError
from .paper_archive import FROM_STORE, fill_from_archive, load_archive

log = logging.getLogger(__name__)

VARIETIES = ("HWR", "DWR")
#: Physical AOR of the paper (five repeats, left and right flanks), deg.
PHYSICAL_AOR_DEG = {"HWR": 32.38, "DWR": 33.46}
#: The calibrated points (friction_rr, rolling_rr), section "Verification test".
VERIFICATION_POINT = {"HWR": (0.5, 0.0146), "DWR": (0.55, 0.0258)}
#: The paper's EDEM verification replicates at those points, deg (text of "Verification test").
VERIFICATION_AOR_DEG = {"HWR": (32.64, 34.02, 33.27), "DWR": (33.29, 32.70, 33.36)}
#: The paper's clumps (spheres per grain) and the rig values the paper gives.
PAPER_SPHERES = {"HWR": 9, "DWR": 7}
PAPER_RIG = {"outlet_diameter_mm": 15.0, "tube_length_mm": 50.0, "outlet_height_mm": 50.0}
PAPER_FILL_MASS_G = 40.0
#: Rolling-friction model closest to EDEM's (the reference variant) and the reference time step.
REFERENCE_ROLLING = "cdt"
REFERENCE_DT_FRACTION = 0.5
#: The model variant that uses the paper's settings (the others are named by what differs).
PAPER_VARIANT = "paper settings"
NOT_RUN = "not run"
#: Status of a paper setting that none of the given campaign files covers.
NO_CAMPAIGN = "not run (no campaign)"
_TOL = 1e-9
_RESULT_COLS = ("aor_deg", "aor_left_deg", "aor_right_deg", "aor_azimuthal_deg", "aor_photo_deg", "taps",
                "wall_time_s", "pile_height_mm")


def paper_table6(path: str | Path | None = None) -> pd.DataFrame:
    """The paper's Table 6: step, friction_rr, rolling_rr, HWR and DWR AOR (deg), relative errors.

    Parameters
    ----------
    path : str or Path, optional
        Another CSV of the same layout; default the packaged ``ricecal/data/paper_table6.csv``.
    """
    src = Path(path) if path is not None else resources.files("ricecal").joinpath("data/paper_table6.csv")
    try:
        with src.open("r", encoding="utf-8") as fh:
            df = pd.read_csv(fh)
    except (OSError, ValueError) as err:
        raise InputError(f"{src}: cannot read the paper's Table 6 ({err})") from err
    need = {"step", "friction_rr", "rolling_rr", *VARIETIES}
    if not need <= set(df.columns):
        raise InputError(f"{src}: Table 6 needs the columns {sorted(need)}, has {list(df.columns)}")
    return df


def paper_settings(table6: pd.DataFrame | None = None) -> pd.DataFrame:
    """The paper's settings with an AOR, long form: Table 6 steps and the verification point.

    Returns
    -------
    DataFrame
        Columns ``variety, setting, step, friction_rr, rolling_rr, paper_aor_deg,
        paper_sd_deg, paper_n, physical_aor_deg``; ``setting`` is ``step 1`` ... ``step 6``
        or ``verification`` (whose AOR is the mean of the three replicates, sd over them).
    """
    t6 = paper_table6() if table6 is None else table6
    rows = []
    for v in VARIETIES:
        for _, r in t6.iterrows():
            rows.append({"variety": v, "setting": f"step {int(r['step'])}", "step": int(r["step"]),
                         "friction_rr": float(r["friction_rr"]), "rolling_rr": float(r["rolling_rr"]),
                         "paper_aor_deg": float(r[v]), "paper_sd_deg": math.nan, "paper_n": 1})
        reps = np.array(VERIFICATION_AOR_DEG[v])
        fr, rr = VERIFICATION_POINT[v]
        rows.append({"variety": v, "setting": "verification", "step": None, "friction_rr": fr, "rolling_rr": rr,
                     "paper_aor_deg": round(float(reps.mean()), 4), "paper_sd_deg": round(float(reps.std(ddof=1)), 4),
                     "paper_n": len(reps)})
    df = pd.DataFrame(rows)
    df["step"] = df["step"].astype("Int64")
    df["physical_aor_deg"] = df["variety"].map(PHYSICAL_AOR_DEG)
    return df


def variant_of(design: Design) -> str:
    """What differs from the paper's settings in a design (``paper settings`` if nothing).

    Raises
    ------
    InputError
        If the sample label is not one of the paper's varieties.
    """
    v = design.sample.label
    if v not in VARIETIES:
        raise InputError(f"{design.source or design.name}: sample.label {v!r} is not one of the paper's "
                         f"varieties ({', '.join(VARIETIES)}); paper-compare needs label HWR or DWR")
    parts = []
    if design.contact.rolling_friction != REFERENCE_ROLLING:
        parts.append(f"{design.contact.rolling_friction} rolling friction")
    if design.contact.rolling_lever == "edem":
        parts.append("EDEM rolling lever")
    if design.sample.spheres_per_grain != PAPER_SPHERES[v]:
        parts.append(f"{design.sample.spheres_per_grain}-sphere clump")
    if design.contact.cohesion:
        parts.append(f"{design.contact.cohesion} cohesion")
    if abs(design.fill_mass_g - PAPER_FILL_MASS_G) > _TOL:
        parts.append(f"{design.fill_mass_g:g} g")
    rig = design.rig.as_dict()
    if any(abs(rig[k] - val) > _TOL for k, val in PAPER_RIG.items()):
        parts.append("other rig")
    if abs(design.simulation.dt_fraction - REFERENCE_DT_FRACTION) > _TOL:
        parts.append(f"dt_fraction {design.simulation.dt_fraction:g}")
    return ", ".join(parts) or PAPER_VARIANT


def photo_aor(run_dir: Path, window=(0.2, 0.8), mm_per_px: float = 0.125) -> float:
    """AOR of a finished run measured as a photograph of it would be, deg.

    The settled particles are rendered as the orthographic front camera of a recording sees
    them (:func:`ricecal.simrun.pile_profile`, ``via="photo"``) and the same flank fit is
    applied: the measurement the paper made, against the particle envelope of ``aor_deg``.
    ``nan`` (with a warning) when the run directory cannot be measured.
    """
    from .post import fit_flanks
    from .simrun import load_finished_run, pile_profile

    try:
        return float(fit_flanks(pile_profile(load_finished_run(run_dir), "photo", mm_per_px), window).aor_deg)
    except RicecalError as err:
        log.warning("%s: no photo-like AOR: %s", run_dir, err)
        return math.nan


def collect_runs(design: Design) -> pd.DataFrame:
    """One row per state point of a design with its stored result, or ``not run``.

    Reads only the design's run store (``output:``); runs nothing. Rows come from
    :func:`ricecal.runner.results_table`, plus ``design``, ``variety``, ``variant``,
    ``rolling_model``, ``spheres_per_grain`` and ``held_at_means`` (the seven other
    factors at the Table 3 means).

    Raises
    ------
    ricecal.errors.ResultError
        If a run directory's statepoint does not match its hash (as ``ricecal run`` does).
    """
    from .deck import prepare
    from .factors import Factors
    from .runner import RunRecord, results_table
    from .statepoint import statepoints
    from .store import RunStore

    store = RunStore(design.output_dir)
    variant = variant_of(design)
    means = Factors().to_dict()
    with tempfile.TemporaryDirectory(prefix="ricecal-compare-") as tmp:  # meshes only fingerprinted here
        records = []
        for sp in statepoints(design):
            prep = prepare(sp, Path(tmp))
            records.append(RunRecord(prep, store.run_dir(prep.hash), store.load_result(prep.hash)))
    df = results_table(records)
    df["aor_photo_deg"] = [photo_aor(r.run_dir, design.post.window) if (r.result or {}).get("status") == "ok"
                           else math.nan for r in records]
    df["status"] = df["status"].replace({"missing": NOT_RUN})
    df["result_source"] = np.where(df["status"] != NOT_RUN, FROM_STORE, "")
    for col in _RESULT_COLS:
        if col not in df:
            df[col] = math.nan
    held_keys = [k for k in means if k not in ("friction_rr", "rolling_rr")]
    held = [all(abs(r.prepared.statepoint.factors.to_dict()[k] - means[k]) <= _TOL for k in held_keys)
            for r in records]
    df.insert(0, "design", design.name)
    df.insert(1, "variety", design.sample.label)
    df.insert(2, "variant", variant)
    df["rolling_model"] = design.contact.rolling_friction
    df["spheres_per_grain"] = design.sample.spheres_per_grain
    df["held_at_means"] = held
    n_done = int((df["status"] != NOT_RUN).sum())
    log.info("%s: %d of %d runs have a result in %s", design.name, n_done, len(df), design.output_dir)
    return df


def _match(settings: pd.DataFrame, variety: str, fr: float, rr: float) -> pd.Series | None:
    m = settings[(settings["variety"] == variety) & ((settings["friction_rr"] - fr).abs() <= _TOL)
                 & ((settings["rolling_rr"] - rr).abs() <= _TOL)]
    return None if m.empty else m.iloc[0]


def _mean(s: pd.Series) -> float:
    s = pd.to_numeric(s, errors="coerce").dropna()
    return float(s.mean()) if len(s) else math.nan


def _sd(col: pd.Series) -> float:
    v = pd.to_numeric(col, errors="coerce").dropna()
    return float(v.std(ddof=1)) if len(v) >= 2 else math.nan


def compare_table(runs: pd.DataFrame, settings: pd.DataFrame | None = None,
                  include_unrun_settings: bool = True) -> pd.DataFrame:
    """Paper against ricecal, one row per variety, variant and (friction_rr, rolling_rr).

    Parameters
    ----------
    runs : DataFrame
        Rows of :func:`collect_runs` (several designs concatenated; a state point in two
        designs counts once, by ``statepoint_hash``).
    settings : DataFrame, optional
        :func:`paper_settings` (default: the paper's).
    include_unrun_settings : bool
        Add a ``not run (no campaign)`` row (``n_seeds`` 0) for every paper setting (paper
        settings variant) that no campaign covers, so the table always has the whole of
        Table 6 and the verification.

    Returns
    -------
    DataFrame
        ``variety, variant, setting, step, friction_rr, rolling_rr, paper_aor_deg,
        paper_sd_deg, physical_aor_deg, n_seeds, n_ok, n_jammed, n_failed, n_not_run,
        taps_total, ricecal_aor_deg, seed_sd_deg, difference_deg, aor_left_deg,
        aor_right_deg, aor_azimuthal_deg, wall_time_s, status``. Means are over the ``ok``
        runs (wall time: over the runs with a result); ``status`` is ``done`` (every seed has
        a result, whatever its status), ``partial``, ``not run`` or ``not run (no campaign)``.
    """
    st = paper_settings() if settings is None else settings
    runs = runs.drop_duplicates("statepoint_hash") if "statepoint_hash" in runs else runs
    rows = []
    for (variety, variant, fr, rr), g in runs.groupby(["variety", "variant", "friction_rr", "rolling_rr"], sort=False):
        p = _match(st, variety, fr, rr) if bool(g["held_at_means"].all()) else None
        ok = g[g["status"] == "ok"]
        n_not = int((g["status"] == NOT_RUN).sum())
        aor = pd.to_numeric(ok["aor_deg"], errors="coerce").dropna()
        mean = float(aor.mean()) if len(aor) else math.nan
        paper = float(p["paper_aor_deg"]) if p is not None else math.nan
        rows.append({
            "variety": variety, "variant": variant,
            "setting": p["setting"] if p is not None else "other",
            "step": p["step"] if p is not None else pd.NA,
            "friction_rr": fr, "rolling_rr": rr, "paper_aor_deg": paper,
            "paper_sd_deg": float(p["paper_sd_deg"]) if p is not None else math.nan,
            "physical_aor_deg": PHYSICAL_AOR_DEG[variety],
            "n_seeds": len(g), "n_ok": len(ok), "n_jammed": int((g["status"] == "jammed").sum()),
            "n_failed": int(g["status"].isin(["failed", "timeout"]).sum()), "n_not_run": n_not,
            "taps_total": int(pd.to_numeric(g["taps"], errors="coerce").fillna(0).sum()),
            "ricecal_aor_deg": mean, "seed_sd_deg": _sd(aor),
            "difference_deg": mean - paper,
            "aor_left_deg": _mean(ok["aor_left_deg"]), "aor_right_deg": _mean(ok["aor_right_deg"]),
            "aor_azimuthal_deg": _mean(ok["aor_azimuthal_deg"]), "azimuthal_sd_deg": _sd(ok["aor_azimuthal_deg"]),
            "aor_photo_deg": _mean(ok["aor_photo_deg"]) if "aor_photo_deg" in ok else math.nan,
            "pile_height_mm": _mean(ok["pile_height_mm"]), "height_sd_mm": _sd(ok["pile_height_mm"]),
            "wall_time_s": _mean(g.loc[g["status"] != NOT_RUN, "wall_time_s"]),
            "status": NOT_RUN if n_not == len(g) else "partial" if n_not else "done",
        })
    table = pd.DataFrame(rows)
    if include_unrun_settings:
        have = {(r["variety"], r["setting"]) for r in rows if r["variant"] == PAPER_VARIANT}
        extra = [{**s, "variant": PAPER_VARIANT, "n_seeds": 0, "n_ok": 0, "n_jammed": 0, "n_failed": 0,
                  "n_not_run": 0, "taps_total": 0, "status": NO_CAMPAIGN}
                 for s in st.to_dict("records") if (s["variety"], s["setting"]) not in have]
        if extra:
            table = pd.concat([table, pd.DataFrame(extra).drop(columns=["paper_n"], errors="ignore")],
                              ignore_index=True)
    return _sorted(table)


def _sorted(table: pd.DataFrame) -> pd.DataFrame:
    if table.empty:
        return table
    key = pd.DataFrame({
        "v": table["variety"].map({v: i for i, v in enumerate(VARIETIES)}),
        "m": (table["variant"] != PAPER_VARIANT).astype(int), "n": table["variant"],
        "s": pd.to_numeric(table["step"], errors="coerce").fillna(7 + (table["setting"] == "other")),
        "f": table["friction_rr"], "r": table["rolling_rr"]})
    order = key.sort_values(list(key.columns), kind="stable").index
    out = table.loc[order].reset_index(drop=True)
    out["step"] = out["step"].astype("Int64")
    return out


def reference_variant(variant: str) -> str:
    """The variant a modelling variant is measured against: the same one without its first choice.

    :func:`variant_of` lists what differs from the paper's settings in a fixed order (rolling
    friction, rolling lever, clump, cohesion, fill mass, rig, time step), so ``11-sphere clump, dt_fraction 0.25``
    is measured against ``dt_fraction 0.25`` (the clump alone differs), and ``epsd2 rolling
    friction`` or ``dt_fraction 0.25`` against the paper settings.
    """
    parts = variant.split(", ")
    return ", ".join(parts[1:]) or PAPER_VARIANT


def pooled_seed_sd(table: pd.DataFrame, sd_col: str = "seed_sd_deg") -> dict[str, tuple[float, int]]:
    """Seed sd pooled over every row of a variety with two ``ok`` seeds or more.

    s_p^2 = sum (n_i - 1) s_i^2 / sum (n_i - 1) over the rows (settings and variants);
    returns ``{variety: (s_p, degrees of freedom)}`` (NaN, 0 if no row has two seeds). It
    assumes one seed scatter for every setting of a variety, the usual ANOVA residual.
    ``sd_col`` names the row sd: ``seed_sd_deg`` (front AOR, deg, the default),
    ``azimuthal_sd_deg`` (deg) or ``height_sd_mm`` (pile height, mm).
    """
    if sd_col not in table:
        return {v: (math.nan, 0) for v in table["variety"].unique()}
    out = {}
    for v, g in table.groupby("variety"):
        g = g[(g["n_ok"] >= 2) & g[sd_col].notna()]
        df = int((g["n_ok"] - 1).sum())
        out[v] = (math.sqrt(float(((g["n_ok"] - 1) * g[sd_col] ** 2).sum()) / df) if df else math.nan, df)
    return out


def scatter_comparison(table: pd.DataFrame, settings: pd.DataFrame | None = None) -> pd.DataFrame:
    """The paper's replicate scatter against ricecal's seed scatter: could they be the same?

    The paper repeats only its verification point (three EDEM runs a variety). If EDEM
    scattered like ricecal's seeds (:func:`pooled_seed_sd`, front AOR), the ratio of the two
    variances would follow an F distribution with (n_paper - 1, df) degrees of freedom.

    Returns
    -------
    DataFrame
        ``variety, paper_sd_deg, paper_df, ricecal_sd_deg, ricecal_df, sd_ratio, ratio_ci_lo,
        ratio_ci_hi, p_this_small``: sd ratio paper / ricecal with its 95 % interval, and the
        probability of a paper sd this small or smaller if both codes scattered alike
        (one-sided F test). NaN where a variety lacks the seeds.
    """
    from scipy import stats

    st = paper_settings() if settings is None else settings
    pooled = pooled_seed_sd(table)
    rows = []
    for v in VARIETIES:
        ver = st[(st["variety"] == v) & (st["setting"] == "verification")].iloc[0]
        s_paper, df_paper = float(ver["paper_sd_deg"]), int(ver["paper_n"]) - 1
        s_r, df_r = pooled.get(v, (math.nan, 0))
        row = {"variety": v, "paper_sd_deg": s_paper, "paper_df": df_paper, "ricecal_sd_deg": s_r,
               "ricecal_df": df_r, "sd_ratio": math.nan, "ratio_ci_lo": math.nan, "ratio_ci_hi": math.nan,
               "p_this_small": math.nan}
        if df_r > 0 and df_paper > 0 and s_r > 0:
            f = (s_paper / s_r) ** 2
            row.update(sd_ratio=math.sqrt(f), p_this_small=float(stats.f.cdf(f, df_paper, df_r)),
                       ratio_ci_lo=math.sqrt(f / stats.f.ppf(0.975, df_paper, df_r)),
                       ratio_ci_hi=math.sqrt(f / stats.f.ppf(0.025, df_paper, df_r)))
        rows.append(row)
    return pd.DataFrame(rows)


def variant_effects(table: pd.DataFrame) -> pd.DataFrame:
    """Each modelling variant against its reference variant (:func:`reference_variant`), same setting.

    Returns
    -------
    DataFrame
        ``variety, variant, reference, setting, reference_aor_deg, variant_aor_deg, effect_deg,
        effect_se_deg, effect_se_pooled_deg, pooled_df`` (variant minus reference, deg), then
        the same effect on the azimuthal-mean AOR and on the pile height with their pooled
        standard errors: ``azimuthal_effect_deg, azimuthal_se_pooled_deg, height_effect_mm,
        height_se_pooled_mm``. The first standard error is from the two rows' own seed sds,
        NaN unless both sides have at least two ``ok`` seeds; the pooled ones are
        :func:`pooled_seed_sd` x sqrt(1/n_a + 1/n_b), so they exist for one seed a side too.
        Only settings where both have a front-AOR mean.
    """
    ref = table.set_index(["variety", "variant", "setting"])
    pooled = pooled_seed_sd(table)
    pooled_az = pooled_seed_sd(table, "azimuthal_sd_deg")
    pooled_h = pooled_seed_sd(table, "height_sd_mm")
    rows = []
    for _, r in table[(table["variant"] != PAPER_VARIANT) & (table["setting"] != "other")].iterrows():
        base = reference_variant(r["variant"])
        key = (r["variety"], base, r["setting"])
        if key not in ref.index or not (math.isfinite(r["ricecal_aor_deg"])
                                        and math.isfinite(ref.loc[key, "ricecal_aor_deg"])):
            continue
        a, b = ref.loc[key], r
        se = math.sqrt(a["seed_sd_deg"] ** 2 / a["n_ok"] + b["seed_sd_deg"] ** 2 / b["n_ok"]) \
            if min(a["n_ok"], b["n_ok"]) >= 2 else math.nan
        k = math.sqrt(1 / a["n_ok"] + 1 / b["n_ok"])
        rows.append({"variety": key[0], "variant": r["variant"], "reference": base, "setting": key[2],
                     "reference_aor_deg": a["ricecal_aor_deg"], "variant_aor_deg": b["ricecal_aor_deg"],
                     "effect_deg": b["ricecal_aor_deg"] - a["ricecal_aor_deg"], "effect_se_deg": se,
                     "effect_se_pooled_deg": pooled[key[0]][0] * k, "pooled_df": pooled[key[0]][1],
                     "azimuthal_effect_deg": (b.get("aor_azimuthal_deg", math.nan)
                                              - a.get("aor_azimuthal_deg", math.nan)),
                     "azimuthal_se_pooled_deg": pooled_az[key[0]][0] * k,
                     "height_effect_mm": b.get("pile_height_mm", math.nan) - a.get("pile_height_mm", math.nan),
                     "height_se_pooled_mm": pooled_h[key[0]][0] * k})
    return pd.DataFrame(rows, columns=["variety", "variant", "reference", "setting", "reference_aor_deg",
                                       "variant_aor_deg", "effect_deg", "effect_se_deg", "effect_se_pooled_deg",
                                       "pooled_df", "azimuthal_effect_deg", "azimuthal_se_pooled_deg",
                                       "height_effect_mm", "height_se_pooled_mm"])


#: The AOR measurement choices: (name, words, minuend, subtrahend), per run, deg.
MEASUREMENTS = (
    ("photo", "photo-like silhouette minus the envelope (rendered front photo, same fit)", "aor_photo_deg", "aor_deg"),
    ("azimuthal", "azimuthal mean minus the front envelope (every view direction)", "aor_azimuthal_deg", "aor_deg"),
    ("flanks", "left flank minus right flank (the front envelope is their mean)", "aor_left_deg", "aor_right_deg"),
)


def measurement_effects(runs: pd.DataFrame) -> pd.DataFrame:
    """The AOR measurement as a modelling choice: one way of measuring against another, per run.

    Paired within each ``ok`` run (same pile), so seed scatter cancels; over every variant and
    setting of a variety (:data:`MEASUREMENTS`).

    Returns
    -------
    DataFrame
        ``variety, measurement, description, n_runs, mean_diff_deg, sd_diff_deg, max_abs_diff_deg``.
    """
    ok = runs[runs["status"] == "ok"]
    rows = []
    for v in VARIETIES:
        g = ok[ok["variety"] == v]
        for name, words, a, b in MEASUREMENTS:
            d = (g[a] - g[b]).dropna() if a in g and b in g else pd.Series(dtype=float)
            rows.append({"variety": v, "measurement": name, "description": words, "n_runs": len(d),
                         "mean_diff_deg": _mean(d), "sd_diff_deg": _sd(d),
                         "max_abs_diff_deg": float(d.abs().max()) if len(d) else math.nan})
    return pd.DataFrame(rows, columns=["variety", "measurement", "description", "n_runs", "mean_diff_deg",
                                       "sd_diff_deg", "max_abs_diff_deg"])


def collect(design_paths: Sequence[str | Path]) -> pd.DataFrame:
    """:func:`collect_runs` of every design file, concatenated (same columns)."""
    from .config import load_design

    if not design_paths:
        raise InputError("paper-compare: give at least one campaign file (e.g. campaigns/paper/*.yaml)")
    frames = [collect_runs(load_design(p)) for p in design_paths]
    return pd.concat(frames, ignore_index=True, sort=False)


def paper_compare(design_paths: Sequence[str | Path], out_dir: str | Path,
                  archive: str | Path | None = None) -> dict[str, Any]:
    """Collect, compare, check the trend and write the outputs; what the CLI runs.

    Parameters
    ----------
    design_paths : sequence of str or Path
        Campaign files (``campaigns/paper/*.yaml``).
    out_dir : str or Path
        Folder for the outputs (:func:`ricecal.paper_plot.write_outputs`).
    archive : str or Path, optional
        A ``runs.csv`` of earlier runs: its records fill the state points the run store has no
        result for (:mod:`ricecal.paper_archive`; read before ``out_dir``'s is rewritten).

    Returns
    -------
    dict
        ``table`` and ``trend`` (DataFrames), ``runs`` (per run), ``files`` (written paths).
    """
    from .paper_plot import write_outputs
    from .paper_trend import trend_table

    runs = collect(design_paths)
    if archive is not None:
        runs = fill_from_archive(runs, load_archive(archive))
    table = compare_table(runs)
    trend = trend_table(table)
    files = write_outputs(table, trend, runs, Path(out_dir))
    return {"table": table, "trend": trend, "runs": runs, "files": files}
