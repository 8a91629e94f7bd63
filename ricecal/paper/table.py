"""Paper against ricecal: one row per setting and model variant, seed scatter, variant effects.

Pure functions on the runs collected by :func:`ricecal.paper.compare.collect_runs`.
"""

from __future__ import annotations

import math

import pandas as pd

from ricecal.paper.settings import (_TOL, NOT_RUN, NO_CAMPAIGN, PAPER_VARIANT, PHYSICAL_AOR_DEG, VARIETIES, paper_settings)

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
