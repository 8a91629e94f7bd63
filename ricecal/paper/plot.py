"""Outputs of :mod:`ricecal.paper.compare`: CSV, a markdown table and the Table 6 plot.

The plot draws, per variety, the paper's EDEM AOR along Table 6 (and at its verification
point) against ricecal's seed means with seed-sd error bars; settings without a ricecal
result are marked ``not run`` on the axis instead of being drawn.
"""

from __future__ import annotations

import datetime as _dt
import logging
import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

from ricecal.figures import plt, save_png
from ricecal.paper.archive import ARCHIVE_PREFIX, archived
from ricecal.paper.settings import NOT_RUN, PAPER_VARIANT, PHYSICAL_AOR_DEG, VARIETIES, paper_table6
from ricecal.paper.table import measurement_effects, scatter_comparison, variant_effects
from ricecal.paper.trend import MIN_TREND_STEPS
from ricecal.fileio import atomic_write

log = logging.getLogger(__name__)

TABLE_CSV, RUNS_CSV, TREND_CSV, TABLE_MD, PLOT_PNG = "table.csv", "runs.csv", "trend.csv", "table.md", "aor-table6.png"
#: Columns of the markdown table: (column, header, format).
MD_COLUMNS = (
    ("variety", "variety", "{}"), ("variant", "variant", "{}"), ("setting", "setting", "{}"),
    ("friction_rr", "μs rr", "{:.2f}"), ("rolling_rr", "μr rr", "{:.4g}"),
    ("paper_aor_deg", "paper AOR / °", "{:.2f}"), ("ricecal_aor_deg", "ricecal AOR / °", "{:.2f}"),
    ("seed_sd_deg", "seed sd / °", "{:.2f}"), ("difference_deg", "ricecal − paper / °", "{:+.2f}"),
    ("n_ok", "ok", "{:d}"), ("n_jammed", "jammed", "{:d}"), ("n_failed", "failed", "{:d}"),
    ("n_not_run", "not run", "{:d}"), ("taps_total", "taps", "{:d}"),
    ("aor_left_deg", "left / °", "{:.2f}"), ("aor_right_deg", "right / °", "{:.2f}"),
    ("aor_azimuthal_deg", "azimuthal / °", "{:.2f}"), ("aor_photo_deg", "photo-like / °", "{:.2f}"),
    ("pile_height_mm", "height / mm", "{:.1f}"), ("wall_time_s", "wall / min", "min"),
    ("status", "status", "{}"),
)

EFFECT_COLUMNS = (
    ("variety", "variety", "{}"), ("variant", "variant", "{}"), ("reference", "against", "{}"),
    ("setting", "setting", "{}"), ("reference_aor_deg", "reference / °", "{:.2f}"), ("variant_aor_deg", "variant / °", "{:.2f}"),
    ("effect_deg", "effect / °", "{:+.2f}"), ("effect_se_deg", "± se / °", "{:.2f}"),
    ("effect_se_pooled_deg", "± se, pooled seed sd / °", "{:.2f}"),
    ("azimuthal_effect_deg", "azimuthal effect / °", "{:+.2f}"), ("azimuthal_se_pooled_deg", "± se / °", "{:.2f}"),
    ("height_effect_mm", "height effect / mm", "{:+.2f}"), ("height_se_pooled_mm", "± se / mm", "{:.2f}"),
)

MEASUREMENT_COLUMNS = (
    ("variety", "variety", "{}"), ("description", "measurement", "{}"), ("n_runs", "runs", "{:d}"),
    ("mean_diff_deg", "mean difference / °", "{:+.2f}"), ("sd_diff_deg", "sd / °", "{:.2f}"),
    ("max_abs_diff_deg", "max |diff| / °", "{:.2f}"),
)
SCATTER_COLUMNS = (
    ("variety", "variety", "{}"), ("paper_sd_deg", "paper sd / °", "{:.2f}"), ("paper_df", "paper df", "{:d}"),
    ("ricecal_sd_deg", "ricecal sd / °", "{:.2f}"), ("ricecal_df", "ricecal df", "{:d}"),
    ("sd_ratio", "ratio", "{:.2f}"), ("ratio_ci_lo", "95 % low", "{:.2f}"), ("ratio_ci_hi", "95 % high", "{:.2f}"),
    ("p_this_small", "p", "{:.3f}"),
)


def _cell(value: Any, fmt: str) -> str:
    if value is None or value is pd.NA or (isinstance(value, float) and math.isnan(value)):
        return "–"
    if fmt == "min":
        return f"{float(value) / 60:.1f}"
    if fmt == "{:d}":
        return str(int(value))
    return fmt.format(value)


def markdown_table(df: pd.DataFrame, columns: Sequence[tuple[str, str, str]] = MD_COLUMNS) -> str:
    """A GitHub-markdown table of ``df`` (missing values as ``–``).

    Parameters
    ----------
    df : DataFrame
        The rows.
    columns : sequence of (column, header, format)
        Which columns, their headers and ``str.format`` patterns (``"min"``: seconds as minutes).
    """
    cols = [c for c in columns if c[0] in df.columns]
    lines = ["| " + " | ".join(h for _, h, _ in cols) + " |",
             "|" + "|".join("---" if f == "{}" else "---:" for _, _, f in cols) + "|"]
    for _, row in df.iterrows():
        lines.append("| " + " | ".join(_cell(row[c], f) for c, _, f in cols) + " |")
    return "\n".join(lines) + "\n"


def trend_summary_markdown(trend: pd.DataFrame) -> str:
    """The trend statements as one table: runs, Spearman ρ, slope with its 95 % interval, sign agreement."""
    lines = ["| variety | variant | AOR measure | steps | runs | Spearman ρ | slope (95 % interval) | "
             "agreement would give (paper sd; ricecal sd) | corrected, paper sd | corrected, ricecal sd "
             "| step changes with the paper's sign |",
             "|---|---|---|---:|---:|---:|---|---:|---|---|---:|"]

    def interval(r: pd.Series, c: str, lo: str, hi: str) -> str:
        if not np.isfinite(r.get(c, math.nan)):
            return "–"
        return f"{r[c]:.2f} ({r[lo]:.2f} to {r[hi]:.2f})" if np.isfinite(r[lo]) else f"{r[c]:.2f}"

    for _, r in trend.iterrows():
        rho = "–" if not np.isfinite(r["spearman_rho"]) else f"{r['spearman_rho']:+.2f}"
        lines.append(f"| {r['variety']} | {r['variant']} | {r['measure']} | {int(r['n_steps'])} | {int(r['n_runs'])} "
                     f"| {rho} | {interval(r, 'slope', 'slope_ci_lo', 'slope_ci_hi')} "
                     f"| {_cell(r.get('reliability'), '{:.2f}')}; {_cell(r.get('reliability_ricecal_sd'), '{:.2f}')} "
                     f"| {interval(r, 'slope_corrected', 'corrected_ci_lo', 'corrected_ci_hi')} "
                     f"| {interval(r, 'slope_corrected_ricecal_sd', 'corrected_ricecal_sd_ci_lo', 'corrected_ricecal_sd_ci_hi')} "
                     f"| {int(r['n_sign_agree'])} of {int(r['n_pairs'])} |")
    return "\n".join(lines) + "\n"


def paper_rows_markdown(table: pd.DataFrame) -> str:
    """The paper-settings rows in short: paper AOR, ricecal front mean (seed sd), ok of run, azimuthal, height."""
    t = table[table["variant"] == PAPER_VARIANT]
    lines = ["| | setting | μs, μr | paper (EDEM) | ricecal front, mean (sd) | ok of run | azimuthal mean | pile height |",
             "|---|---|---|---:|---:|---:|---:|---:|"]
    for _, r in t.iterrows():
        run = int(r["n_seeds"] - r["n_not_run"])
        sd = r.get("seed_sd_deg", math.nan)
        front = _cell(r["ricecal_aor_deg"], "{:.2f}") + (f" ({sd:.2f})" if np.isfinite(sd) else "")
        lines.append(f"| {r['variety']} | {r['setting']} | {r['friction_rr']:.2f}, {r['rolling_rr']:g} | "
                     f"{_cell(r['paper_aor_deg'], '{:.2f}')} | {front} | {int(r['n_ok'])} of {run} | "
                     f"{_cell(r.get('aor_azimuthal_deg'), '{:.2f}')} | {_cell(r.get('pile_height_mm'), '{:.1f}')} mm |")
    return "\n".join(lines) + "\n"


def markdown_report(table: pd.DataFrame, trend: pd.DataFrame, runs: pd.DataFrame) -> str:
    """The markdown file: the table, the trend statements, the modelling-choice effects."""
    effects = variant_effects(table)
    n_not = int((runs["status"] == NOT_RUN).sum()) if "status" in runs else 0
    n_all = int(runs["statepoint_hash"].nunique()) if "statepoint_hash" in runs else len(runs)
    uniq = runs.drop_duplicates("statepoint_hash") if "statepoint_hash" in runs else runs
    src = uniq["result_source"].astype(str) if "result_source" in uniq else pd.Series([], dtype=str)
    from_arch = src[archived(src)]
    from_archive = (f" ({len(from_arch)} of them from archived records, "
                    f"`{from_arch.iloc[0].removeprefix(ARCHIVE_PREFIX)}`: run earlier under the hash in "
                    "`archived_hash`, matched by campaign, variant, seed and factors)" if len(from_arch) else "")
    parts = [
        "# ricecal (LIGGGHTS) against the paper's EDEM angles of repose",
        "",
        f"Written by `ricecal paper-compare` on {_dt.date.today().isoformat()} from "
        f"{', '.join(sorted(runs['design'].unique())) if 'design' in runs else 'no design'}. "
        f"{n_all - n_not} of {n_all} runs have a result{from_archive}; rows marked *not run* have no ricecal value "
        "(nothing is filled in). Paper AOR: Table 6 (one EDEM run per step) or the mean of the three "
        "verification replicates. ricecal AOR: mean over the `ok` seeds of the front-silhouette fit "
        "(20–80 % of the pile height); left/right/azimuthal: means of those fits. Physical AOR: "
        + ", ".join(f"{v} {PHYSICAL_AOR_DEG[v]:.2f}°" for v in VARIETIES) + ".",
        "",
        markdown_table(table),
        "## Trend along Table 6",
        "",
        *[f"- {s}" for s in trend["statement"]],
        "",
        trend_summary_markdown(trend) if not trend.empty else "",
        "## The paper-settings rows in short",
        "",
        paper_rows_markdown(table),
        "## Modelling choices (variant minus its reference variant, same setting)",
        "",
        markdown_table(effects, EFFECT_COLUMNS) if not effects.empty else "No variant has a mean at a setting "
        "where its reference variant has one yet.\n",
        "## AOR measurement (two ways of measuring the same pile, paired per run)",
        "",
        markdown_table(measurement_effects(runs), MEASUREMENT_COLUMNS),
        "## Seed scatter: the paper's verification replicates against ricecal's seeds",
        "",
        "Front AOR sd. The paper's: its three verification replicates; ricecal's: pooled over every "
        "row with two `ok` seeds or more. p: the chance of a paper sd this small if EDEM scattered "
        "like ricecal (one-sided F test).",
        "",
        markdown_table(scatter_comparison(table), SCATTER_COLUMNS),
    ]
    return "\n".join(parts)


def _missing_words(row: pd.Series) -> str:
    """Why a setting has no ricecal mean: what its runs did."""
    parts = [f"{int(row[c])} {w}" for c, w in (("n_failed", "failed"), ("n_jammed", "jammed")) if row.get(c, 0) > 0]
    return ", ".join(parts) or NOT_RUN


#: The plot's rows: (mean column, seed-sd column, per-run column, words); a row whose columns
#: the table lacks is left out.
PLOT_MEASURES = (("ricecal_aor_deg", "seed_sd_deg", "aor_deg", "front envelope AOR (the paper's measure)"),
                 ("aor_azimuthal_deg", "azimuthal_sd_deg", "aor_azimuthal_deg", "azimuthal-mean AOR"))


def _panel(ax, t: pd.DataFrame, runs: pd.DataFrame | None, v: str, colors: dict[str, str],
           cols: tuple[str, str, str, str]) -> None:
    """One variety and one AOR measure: the paper's Table 6 line, then every variant's means."""
    mean_col, sd_col, run_col, words = cols
    paper = t[t["variant"] == PAPER_VARIANT].sort_values("x")
    steps = paper[paper["setting"] != "verification"]
    ax.plot(steps["x"], steps["paper_aor_deg"], "ks-", label="paper (EDEM), Table 6")
    ver = paper[paper["setting"] == "verification"]
    if not ver.empty:
        ax.errorbar(ver["x"], ver["paper_aor_deg"], yerr=ver["paper_sd_deg"].fillna(0), fmt="kD", capsize=3,
                    label="paper verification (mean ± sd of 3)")
    ax.axhline(PHYSICAL_AOR_DEG[v], color="tab:red", ls="--", lw=1, label=f"physical {PHYSICAL_AOR_DEG[v]:g}°")
    variants = [PAPER_VARIANT] + sorted(set(t["variant"]) - {PAPER_VARIANT})
    for i, name in enumerate(variants):
        d = t[(t["variant"] == name) & t[mean_col].notna()].sort_values("x")
        if d.empty:
            continue
        color = colors[name]
        steps_line = i == 0 or d["step"].notna().sum() >= MIN_TREND_STEPS  # a Table 6 series: a line
        for part, fmt, label in ((d[d["setting"] != "verification"], ("o-" if i == 0 else "^--") if steps_line
                                  else "^", f"ricecal, {name}"),
                                 (d[d["setting"] == "verification"], "D", None)):
            if not part.empty:
                ax.errorbar(part["x"] + 0.12 * i, part[mean_col], yerr=part[sd_col].fillna(0),
                            fmt=fmt, color=color, capsize=3, label=label)
        if runs is not None and run_col in runs:
            ok = runs[(runs["variety"] == v) & (runs["variant"] == name) & (runs["status"] == "ok")]
            for _, r in d.iterrows():
                same = ok[((ok["friction_rr"] - r["friction_rr"]).abs() < 1e-9)
                          & ((ok["rolling_rr"] - r["rolling_rr"]).abs() < 1e-9)]
                ax.plot(np.full(len(same), r["x"] + 0.12 * i + 0.06), same[run_col], ".", color=color,
                        ms=5, alpha=0.8, mew=0)
    for _, r in paper[paper[mean_col].isna()].iterrows():
        ax.annotate(_missing_words(r), (r["x"], 0.02), xycoords=("data", "axes fraction"), ha="center",
                    va="bottom", fontsize=7, color="0.4", rotation=90)
    ax.set_title(f"{v}: {words}", fontsize=9)
    ax.grid(alpha=0.3)


def plot_table6(table: pd.DataFrame, path: Path, runs: pd.DataFrame | None = None) -> Path:
    """Paper AOR against ricecal AOR along Table 6 (and the verification point), per variety.

    One row per AOR measure (:data:`PLOT_MEASURES`: the front envelope, then the azimuthal mean),
    one column per variety. ricecal's seed mean ± sd per setting and variant; with ``runs``,
    every ``ok`` run as a small dot beside it. A paper setting without a ricecal mean says why
    (failed, jammed, not run).
    """
    t6 = paper_table6()
    measures = [m for m in PLOT_MEASURES if m[0] in table and m[1] in table]
    fig, axes = plt.subplots(len(measures), len(VARIETIES), figsize=(11, 4.2 * len(measures)), sharey=True,
                             squeeze=False)
    every = [PAPER_VARIANT] + sorted(set(table["variant"]) - {PAPER_VARIANT})
    palette = [f"C{k}" for k in (0, 1, 2, 4, 5, 6, 8, 9)]  # C3 is tab:red, the physical AOR's line
    colors = {name: palette[k % len(palette)] for k, name in enumerate(every)}  # the same in every panel
    for row, cols in zip(axes, measures):
        for ax, v in zip(row, VARIETIES):
            t = table[table["variety"] == v].copy()
            t["x"] = pd.to_numeric(t["step"], errors="coerce").astype(float)
            t.loc[t["setting"] == "verification", "x"] = 7.5
            _panel(ax, t[t["x"].notna()], runs, v, colors, cols)
            ax.set_xticks([int(r.step) for r in t6.itertuples()] + [7.5])
            ax.set_xticklabels([f"{int(r.step)}\n{r.friction_rr:.2f}\n{r.rolling_rr:.3f}" for r in t6.itertuples()]
                               + ["verif."], fontsize=7)
            ax.set_xlabel("Table 6 step (μs rr, μr rr)")
            ax.legend(fontsize=7, loc="upper left")
        row[0].set_ylabel("AOR / deg (ricecal: seed mean ± sd" + (", dots: runs)" if runs is not None else ")"))
    fig.tight_layout()
    return save_png(fig, path)


def write_outputs(table: pd.DataFrame, trend: pd.DataFrame, runs: pd.DataFrame, out_dir: Path) -> dict[str, Path]:
    """Write ``table.csv``, ``runs.csv``, ``trend.csv``, ``table.md`` and ``aor-table6.png`` into ``out_dir``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = {"table": out_dir / TABLE_CSV, "runs": out_dir / RUNS_CSV, "trend": out_dir / TREND_CSV,
             "markdown": out_dir / TABLE_MD, "plot": out_dir / PLOT_PNG}
    atomic_write(files["table"], table.to_csv(index=False))
    atomic_write(files["trend"], trend.to_csv(index=False))
    atomic_write(files["runs"], runs.to_csv(index=False))
    atomic_write(files["markdown"], markdown_report(table, trend, runs))
    plot_table6(table, files["plot"], runs)
    log.info("paper comparison written to %s", out_dir)
    return files
