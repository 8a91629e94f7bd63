"""Writes a :class:`~ricecal.diagnose.diagnosis.Diagnosis` to its folder.

- ``diagnosis.md``: the report (recording, base calibration, located residuals in words,
  ranked candidates, verdict, fit before and after on fitted and held-out observables,
  runtime and simulation count);
- ``diagnosis.json``: the verdict and the numbers behind it;
- ``residuals.csv``: every item (scalar observable, profile bin): recorded, base, after,
  SE and z; ``candidates.csv``: the ranking; ``calibration.csv``: the base calibration design;
- ``residuals.png``, ``profile.png``, ``candidates.png``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from ricecal.diagnose.candidates import CATALOGUE
from ricecal.diagnose.attribution import MAX_PROBE_RUNGS, PROBE_LADDER, chi2, words
from ricecal.diagnose.base import natural
from ricecal.diagnose.diagnosis import Diagnosis
from ricecal.figures import plt, save_png
from ricecal.diagnose.observables_text import WORDS
from ricecal.fileio import markdown_table, atomic_write, jsonable, write_json


def fit_table(dx: Diagnosis) -> pd.DataFrame:
    """chi2 / n on the fitted and held-out items: base model and, if any, the recalibrated one."""
    rows = []
    tried = (dx.after_setting or {}).get("candidate", "")
    for label, df in (("base (calibrated)", dx.base), (f"recalibrated with {tried}", dx.after)):
        if df is None:
            continue
        for part, items in (("fitted", dx.fit_items), ("held out", dx.held_items)):
            c2, n = chi2(df, items)
            rows.append({"model": label, "observables": part, "chi2": c2, "n": n,
                         "chi2_per_n": c2 / n if n else math.nan})
    return pd.DataFrame(rows)


def residual_frame(dx: Diagnosis) -> pd.DataFrame:
    """One row per item with base and after residuals side by side."""
    cols = ["observable", "kind", "r", "recorded", "n_recorded", "simulated", "se", "z"]
    df = dx.base[cols].rename(columns={"simulated": "base", "se": "se_base", "z": "z_base"})
    df["role"] = ["fitted" if i in dx.fit_items else "held out" if i in dx.held_items else "not used"
                  for i in df.index]
    if dx.after is not None:
        df["after"] = dx.after["simulated"]
        df["z_after"] = dx.after["z"]
    return df


def _fig_residuals(dx: Diagnosis, path: Path) -> Path:
    sc = dx.base[dx.base["kind"] == "scalar"]
    labels = [WORDS[i][1] + (" (held out)" if i in dx.held_items else "") for i in sc.index]
    y = np.arange(len(sc))
    fig, ax = plt.subplots(figsize=(6.5, 0.35 * len(sc) + 1.5))
    ax.barh(y - 0.2, sc["z"], height=0.4, label="base (calibrated)", color="tab:red")
    if dx.after is not None:
        ax.barh(y + 0.2, dx.after.loc[sc.index, "z"], height=0.4, label=f"with {dx.after_setting['candidate']}",
                color="tab:green")
    for v in (-2, 2):
        ax.axvline(v, color="grey", lw=0.8, ls="--")
    ax.axvline(0, color="black", lw=0.8)
    ax.set_yticks(y, labels)
    ax.invert_yaxis()
    ax.set_xlabel("z = (simulated - recorded) / SE")
    ax.legend(loc="best", fontsize=8)
    return save_png(fig, path)


def _fig_profile(dx: Diagnosis, path: Path) -> Path:
    pr = dx.base[dx.base["kind"] == "profile"]
    fig, ax = plt.subplots(figsize=(6.0, 3.6))
    half = pr["se"] / math.sqrt(2)
    ax.fill_between(pr["r"], pr["recorded"] - 2 * half, pr["recorded"] + 2 * half, color="black", alpha=0.15,
                    label="recorded ± 2 SE")
    ax.plot(pr["r"], pr["recorded"], "k-", lw=2, label="recorded")
    ax.plot(pr["r"], pr["simulated"], "r--", label="base (calibrated)")
    if dx.after is not None:
        pa = dx.after[dx.after["kind"] == "profile"]
        ax.plot(pa["r"], pa["simulated"], "g-.", label=f"with {dx.after_setting['candidate']}")
    ax.set_xlabel("r / base radius")
    ax.set_ylabel("height, mm (flanks folded)")
    ax.set_title("flank profile" + (" (held out)" if dx.held_items else ""), fontsize=10)
    ax.legend(fontsize=8)
    return save_png(fig, path)


def _fig_candidates(dx: Diagnosis, path: Path) -> Path | None:
    if not len(dx.ranking):
        return None
    rk = dx.ranking
    fig, ax = plt.subplots(figsize=(6.0, 0.4 * len(rk) + 1.4))
    colors = ["tab:green" if c == dx.verdict.candidate else "tab:grey" for c in rk["candidate"]]
    ax.barh(rk["candidate"], 100 * rk["share_explained"], color=colors)
    ax.axvline(100 * dx.spec.min_share, color="black", ls="--", lw=0.8, label="share needed")
    ax.invert_yaxis()
    ax.set_xlabel("share of the base misfit explained, %")
    for yi, (s, b) in enumerate(zip(rk["share_explained"], rk["delta_bic"])):
        ax.text(max(100 * s, 0) + 1, yi, f"ΔBIC {b:+.1f}", va="center", fontsize=8)
    ax.legend(fontsize=8)
    return save_png(fig, path)


def _md_table(df: pd.DataFrame, floatfmt: str = "{:.3g}") -> str:
    return markdown_table(df, floatfmt)


def markdown(dx: Diagnosis, figures: dict[str, Path | None]) -> str:
    """The report text."""
    rec = dx.recording
    base_chi2, base_dof = chi2(dx.base, dx.fit_items)
    lines = [f"# Diagnosis of {rec.folder.name}", "",
             f"**Verdict: {dx.verdict.text}.**", "",
             f"Recording `{rec.folder.name}`: {len(rec.photos)} photos, {len(rec.discharge)} discharge curves; "
             f"{rec.fill_mass_g:g} g of {dx.design.sample.label} (L {rec.grain.length_mm:g}, B {rec.grain.width_mm:g}, "
             f"T {rec.grain.thickness_mm:g} mm), outlet Ø{rec.rig.outlet_diameter_mm:g} mm "
             f"{rec.rig.outlet_height_mm:g} mm above the plate.", "",
             f"Simulations: {dx.counts['run_now'] + dx.counts['reused'] + dx.counts.get('retried', 0)} LIGGGHTS runs, "
             f"{dx.counts['sim_wall_s'] / 60:.1f} min of LIGGGHTS wall time in all (each run's own "
             f"`wall_time_s`); this invocation ran {dx.counts['run_now']} of them and reused "
             f"{dx.counts['reused']} from the run store, in {dx.wall_time_s / 60:.1f} min"
             + (f"; {dx.counts['retried']} failed run(s) were retried at half the time step (counted once more "
                "each)" if dx.counts.get("retried") else "") + ".", ""]
    if dx.notes:
        lines += ["Notes: " + "; ".join(dx.notes) + ".", ""]
    lines += ["## 1. Base calibration", "",
              f"{', '.join(f.key for f in dx.factors)} calibrated to the recorded "
              f"{', '.join(WORDS[r][1] for r in dx.responses)} over a 2^k factorial plus centre "
              f"({dx.spec.design_seeds} seed(s) a point) and a linear model of every observable:", "",
              _md_table(dx.calibration), "",
              "Calibrated point: " + ", ".join(f"{f.key} {float(f.to_natural(c)):.4g}"
                                               for f, c in zip(dx.factors, dx.coded_cal))
              + f" (simulated with seeds {', '.join(map(str, dx.design.seeds))}).", "",
              *_interval_lines(dx),
              "## 2. Where the residuals lie", "",
              f"{dx.located[0].upper() + dx.located[1:]}.", "",
              f"Fitted observables: chi2 {base_chi2:.1f} on {base_dof} "
              f"(p {dx.p_base:.3g}; Bonferroni |z| bound {dx.z_bound:.2f}). SE: one repeat's scatter pooled over the "
              "recording and every simulated point, sqrt(1/n_rec + 1/n_sim) (a setting whose own scatter exceeds it beyond "
              "chance, p < 0.001, with its own: a funnel that hangs up in one seed and not the next), floored by the "
              "measurement resolution"
              + (", and in quadrature how far a photo and a silhouette of one pile differ (diagnose.instrument; "
                 "it does not shrink with repeats)" if dx.spec.instrument == "measured" else "") + ".", "",
              "![residuals](residuals.png)", "", "![profile](profile.png)", ""]
    lines += ["## 3. Candidate physics", ""]
    if not len(dx.ranking):
        lines += ["Not simulated: the base residuals are within noise "
                  "(set `diagnose.attribute_always: true` to rank the catalogue anyway).", ""]
    else:
        rk = dx.ranking.copy()
        rk["value"] = [dx.signatures[c]["value"] for c in rk["candidate"]]
        rk["setting"] = [CATALOGUE[c].describe(v) for c, v in zip(rk["candidate"], rk["value"])]
        rk["probe"] = [CATALOGUE[c].describe(dx.signatures[c]["probe"]) for c in rk["candidate"]]
        lines += ["Each candidate simulated at its probe around the calibrated point (a probe whose change lies "
                  f"within the simulations' scatter again at {PROBE_LADDER:g} times its distance from the base value, "
                  f"at most {MAX_PROBE_RUNGS} times, while that lies inside the catalogue's bounds; the probe column gives the one whose refit fits best); base and base + "
                  "candidate refitted linearly to the fitted observables; ranked by BIC (chi2 + parameters x ln m).", "",
                  _md_table(rk[["candidate", "probe", "setting", "chi2", "m", "delta_bic", "p_lr",
                               "share_explained", "p_fit"]]), "", "![candidates](candidates.png)", ""]
        lines += [f"- **{c.name}** — {c.story}." for c in (CATALOGUE[n] for n in rk["candidate"])]
        skipped = [n for n, s in dx.signatures.items() if s.get("status") != "ok"]
        if skipped:
            lines += ["", "Not ranked (probe jammed or failed): " + ", ".join(skipped) + "."]
        lines += [""]
    lines += _detection_lines(dx)
    lines += ["## 4. Fit before and after", ""]
    if dx.steps:
        st = pd.DataFrame(dx.steps)
        cols = ["candidate", "step", "words", *[f.key for f in dx.factors], "n_ok", "chi2_fitted", "chi2_held_out"]
        lines += ["Simulated settings of base + candidate, for the significant candidates in the linear refit's "
                  "order until the best two are told apart: step 0 is the probe itself (at the calibrated factors), "
                  "step 1 the linear refit, step 2 the refit after a secant update of the signature from step 1, "
                  "and a last step at the candidate's catalogue bound (at the calibrated factors) when none of "
                  "these fits within noise. A candidate is judged at the setting, of its best fitted one and "
                  "those the fitted observables do not tell from it, whose held-out chi2 is least:", "",
                  _md_table(st[[c for c in cols if c in st.columns]].rename(columns={"words": "setting"})), ""]
    if dx.after is not None:
        lines += [f"Recalibrated: {dx.after_setting['words']}, "
                  + ", ".join(f"{f.key} {dx.after_setting[f.key]:.4g}" for f in dx.factors) + ".", "",
                  _md_table(fit_table(dx)), "", f"After: {words(dx.after)}.", ""]
    else:
        lines += [_md_table(fit_table(dx)), "",
                  "No candidate named, so no recalibration." if dx.verdict.kind != "named" else "", ""]
    lines += _check_lines(dx)
    return "\n".join(lines).rstrip() + "\n"


def _interval_lines(dx: Diagnosis) -> list[str]:
    """The calibrated factors' 95 % interval, in words."""
    ci = dx.cal_interval
    if ci is None or not len(ci):
        return []

    def one(key: str, r) -> str:
        if not (math.isfinite(r["low"]) and math.isfinite(r["high"])):
            return f"{key} not bounded by the responses"
        return f"{key} {r['low']:.4g} to {r['high']:.4g}"
    return ["95 % interval (the responses' SE at the calibrated point carried through the linear model's slopes, "
            "taken as exact): " + "; ".join(one(k, r) for k, r in ci.iterrows()) + ".", ""]


def _detection_lines(dx: Diagnosis) -> list[str]:
    """What this rig can see: each probed candidate's detection limits."""
    det = dx.detection
    if not len(det):
        return []
    rows = []
    for _, d in det.iterrows():
        c = CATALOGUE[d["candidate"]]

        def limit(key: str) -> str:
            return "beyond its range" if d[key] is None or pd.isna(d[key]) else c.describe(d[key])

        rows.append({"candidate": c.name, "at the calibrated point": c.describe(d["base"]),
                     "seen in half of such recordings from": limit("limit_50"), "in nine of ten from": limit("limit_90"),
                     "its range ends at": c.describe(d["bound"]),
                     "share the frictions cannot mimic": f"{d['visible_share']:.2f}",
                     "seen at the probe": f"{100 * d['seen_at_probe']:.0f} %"})
    source = ([f"No candidate was probed in this diagnosis: the limits below are those of this rig's diagnosis "
               f"with every candidate probed ({dx.borrowed_from}, diagnose.detection_from), the same design and "
               "its own recording's repeats and noise.", ""] if dx.borrowed_from else [])
    return ["### What this rig can see", "", *source,
            "For each probed candidate, the size at which the base model would fail its test (chi-square p < "
            f"{dx.spec.alpha:g} or one |z| beyond the Bonferroni bound) in half and in nine of ten recordings like this "
            "one (the same items, repeats and noise), from its probe's signature taken as linear, after the calibrated "
            "factors have absorbed what they can mimic. Below the first size, a verdict of no missing physics does not "
            "rule the candidate out. An on/off candidate has only its probe's size: how often it would be seen there.",
            "", _md_table(pd.DataFrame(rows)), ""]


def check_table(dx: Diagnosis) -> pd.DataFrame:
    """One row per check recording and model: chi2 over every observable, never fitted."""
    rows = []
    for c in dx.checks:
        rows.append({"check recording": c.name, "rig": c.rig_words, "model": "base (calibrated)",
                     "chi2": c.chi2_base, "n": c.n, "chi2_per_n": c.chi2_base / c.n if c.n else math.nan})
        if c.after is not None:
            rows.append({"check recording": c.name, "rig": c.rig_words,
                         "model": f"recalibrated with {dx.after_setting['candidate']}", "chi2": c.chi2_after,
                         "n": c.n, "chi2_per_n": c.chi2_after / c.n if c.n else math.nan})
    return pd.DataFrame(rows)


def _check_lines(dx: Diagnosis) -> list[str]:
    if not dx.checks:
        return []
    lines = ["## 5. Check recordings (never fitted)", "",
             "The calibrated base model and the recalibrated one, simulated at each check recording's rig and "
             "fill with nothing refitted, against every observable of that recording:", "",
             _md_table(check_table(dx)), ""]
    for c in dx.checks:
        if c.base is not None:
            lines += [f"{c.name}, base: {words(c.base)}.", ""]
        if c.after is not None:
            lines += [f"{c.name}, recalibrated: {words(c.after)}.", ""]
    return lines


def write_diagnosis(dx: Diagnosis) -> Path:
    """Write every output of a diagnosis into ``dx.out_dir``; returns the report's path."""
    out = dx.out_dir
    out.mkdir(parents=True, exist_ok=True)
    figs = {"residuals": _fig_residuals(dx, out / "residuals.png"), "profile": _fig_profile(dx, out / "profile.png"),
            "candidates": _fig_candidates(dx, out / "candidates.png")}
    atomic_write(out / "residuals.csv", residual_frame(dx).to_csv())
    atomic_write(out / "candidates.csv", dx.ranking.to_csv(index=False))
    atomic_write(out / "calibration.csv", dx.calibration.to_csv(index=False))
    for c in dx.checks:
        frames = {k: v for k, v in (("base", c.base), ("after", c.after)) if v is not None}
        if frames:
            atomic_write(out / f"check-{c.name}.csv", pd.concat(
                {k: v[["recorded", "simulated", "se", "z"]] for k, v in frames.items()}, axis=1).to_csv())
    write_json(out / "diagnosis.json", jsonable({
        "verdict": dx.verdict.kind, "candidate": dx.verdict.candidate, "text": dx.verdict.text,
        "located": dx.located, "p_base": dx.p_base, "z_bound": dx.z_bound,
        "calibrated": natural(dx.factors, dx.coded_cal),
        "calibrated_95": ({} if dx.cal_interval is None else
                          {k: [r["low"], r["high"]] for k, r in dx.cal_interval.iterrows()}),
        "box": {f.key: [f.low, f.high] for f in dx.factors},
        "edge": [f.key for f, c in zip(dx.factors, dx.coded_cal) if abs(c) >= 0.999],
        "after": dx.after_setting, "model_steps": dx.steps, "fit": fit_table(dx).to_dict("records"),
        "ranking": dx.ranking.to_dict("records"), "simulations": dx.counts, "wall_time_s": dx.wall_time_s,
        "notes": dx.notes, "checks": check_table(dx).to_dict("records"),
        "detection": dx.detection.to_dict("records"),
        "detection_from": dx.borrowed_from or None}))
    report = out / "diagnosis.md"
    atomic_write(report, markdown(dx, figs))
    return report


def diagnose_command(recording: str | Path, design_path: str | Path, out_dir: str | Path | None = None,
                     workers: int | None = None, timeout_s: float | None = None, progress: bool = True,
                     checks: tuple[str | Path, ...] = (), probe_all: bool = False):
    """Implementation of ``ricecal diagnose``: load, run the diagnosis, write it (``probe_all``:
    probe every candidate even when the base model fits).

    Returns
    -------
    (Diagnosis, Path)
        The diagnosis and its report.
    """
    from ricecal.model.design import load_design
    from ricecal.diagnose.diagnosis import run_diagnosis
    from ricecal.sim.launcher import Liggghts
    from ricecal.measure.recording import load_recording
    from ricecal.sim.site import load_site

    rec = load_recording(recording)
    check_recs = tuple(load_recording(c) for c in checks)
    design = load_design(design_path)
    site = load_site()
    dx = run_diagnosis(rec, design, Liggghts(site), workers or site.workers, timeout_s=timeout_s or site.timeout_s,
                       progress=progress, out_dir=Path(out_dir) if out_dir else None, checks=check_recs,
                       probe_all=probe_all)
    return dx, write_diagnosis(dx)


def _index_row(c: str, link: str, concealed: str, dx: dict) -> str:
    """One index row: the case, what it conceals, the verdict, chi2 before and after, runs, wall time."""
    fit = {(r["model"].split(" ")[0], r["observables"]): r["chi2"] for r in dx["fit"]}
    verdict = {"none": "no missing physics", "named": f"**{dx['candidate']}**",
               "ambiguous": "ambiguous (not named)",
               "unexplained": "not explained by the catalogue",
               "unconfirmed": "not confirmed by the check recording"}[dx["verdict"]]

    def pair(part):
        b, a = fit.get(("base", part)), fit.get(("recalibrated", part))
        return "" if b is None else f"{b:.1f}" + ("" if a is None else f" -> {a:.1f}")

    checks: dict[str, dict] = {}
    for r in dx.get("checks", []):
        e = checks.setdefault(r["check recording"], {"rig": r["rig"].split(",")[0], "chi2": []})
        e["chi2"].append(f"{r['chi2']:.1f}")
    check = "; ".join(f"{' -> '.join(e['chi2'])} ({e['rig']})" for e in checks.values())
    sims = dx["simulations"]
    return (f"| [{c}]({link}/diagnosis.md) | {concealed} | {verdict} | {pair('fitted')} | {pair('held out')} | "
            f"{check} | {sims['run_now'] + sims['reused']} | {sims.get('sim_wall_s', math.nan) / 60:.0f} min |")


INDEX_HEADER = ("| case | concealed in the recording | verdict | fitted chi2 base -> after | held-out chi2 base -> "
                "after | check recording chi2 base -> after | runs | LIGGGHTS wall time |\n"
                "|---|---|---|---|---|---|---|---|")
#: Report folders of the independent lab's recordings (campaigns/independent) inside the docs folder.
INDEPENDENT_PREFIX = "independent-"
#: Report folders of the independent lab's recordings on the 16 g mid rig (campaigns/diagnose/mid.yaml).
MID_PREFIX = "mid-"
#: The lab's physics key (truth.json) of each calibrated factor.
LAB_KEYS = {"friction_rr": "mu_rr", "rolling_rr": "mur_rr", "friction_rs": "mu_rs", "rolling_rs": "mur_rs"}
MID_HEADER = ("| case | concealed in the recording | verdict | calibrated (95 % interval) | the lab's truth | fitted chi2 "
              "base -> after | held-out chi2 base -> after | runs | LIGGGHTS wall time |\n"
              "|---|---|---|---|---|---|---|---|---|")


def _mid_row(case: str, link: str, truth: dict, dx: dict) -> str:
    """A mid-rig index row: the index row's columns with the calibrated frictions beside the lab's truth."""
    cells = _index_row(case, link, truth.get("concealed", "?"), dx).strip().strip("|").strip().split(" | ")
    cal, ci = dx.get("calibrated", {}), dx.get("calibrated_95", {})

    def interval(k: str) -> str:
        lo, hi = (ci.get(k) or [None, None])
        inside = ("" if lo is None or hi is None or k not in LAB_KEYS or LAB_KEYS[k] not in truth.get("physics", {})
                  else (" (truth inside)" if lo <= truth["physics"][LAB_KEYS[k]] <= hi else " (truth outside)"))
        span = "unbounded" if lo is None or hi is None or not (math.isfinite(lo) and math.isfinite(hi)) \
            else f"{lo:.3g}-{hi:.3g}"
        return f"{k} {cal[k]:.3g} ({span}){inside}"
    phys = truth.get("physics", {})
    lab = ", ".join(f"{k} {phys[LAB_KEYS[k]]:g}" for k in cal if LAB_KEYS.get(k) in phys)
    return "| " + " | ".join(cells[:3] + ["; ".join(interval(k) for k in cal), lab] + cells[3:5] + cells[6:]) + " |"


def detection_summary(docs: Path, rigs: Sequence[tuple[str, str]]) -> str:
    """Markdown: each candidate's detection limits on each rig, from the rigs' null diagnoses.

    ``rigs`` pairs a rig's name with its null report folder inside ``docs``; a rig whose null
    diagnosis has no detection (its candidates were not probed) is said so.
    """
    import json

    rows: dict[str, dict[str, str]] = {}
    names, missing = [], []
    for rig, folder in rigs:
        f = docs / folder / "diagnosis.json"
        det = json.loads(f.read_text()).get("detection", []) if f.is_file() else []
        if not det:
            missing.append(rig)
            continue
        names.append(rig)
        for d in det:
            c = CATALOGUE.get(d["candidate"])
            if c is None:
                continue

            def lim(key: str) -> str:
                v = d.get(key)
                return "beyond its range" if v is None or (isinstance(v, float) and math.isnan(v)) else c.describe(v)
            rows.setdefault(c.name, {})[rig] = (f"{lim('limit_50')} / {lim('limit_90')} (base {c.describe(d['base'])}; "
                                                f"range to {c.describe(d['bound'])})")
    if not names:
        return ""
    head = "| candidate | " + " | ".join(f"{r}: half / nine in ten" for r in names) + " |\n|---|" + "---|" * len(names)
    body = "\n".join(f"| {c} | " + " | ".join(v.get(r, "not probed") for r in names) + " |" for c, v in rows.items())
    return ("## What each rig can see\n\n"
            "The size of each catalogue candidate at which the rig's base model would fail its test in half and in nine "
            "of ten recordings like its null case (the same observables, repeats and noise; the probe's signature taken "
            "as linear, after the calibrated frictions absorb what they can mimic), from each rig's null diagnosis "
            "(`diagnosis.json`, `detection`). A \"no missing physics\" verdict on that rig cannot rule out a candidate "
            "below its first size.\n\n" + head + "\n" + body + "\n"
            + (f"\nNot measured on: {', '.join(missing)} (its null diagnosis did not probe the candidates).\n"
               if missing else ""))


def write_index(docs_dir: str | Path, truth_dir: str | Path, cases: list[str]) -> Path:
    """``docs_dir/README.md``: one row per proof case (what was concealed, what diagnose said).

    Each case ``c`` has its truth in ``truth_dir/truth-<c>.yaml`` (whose ``# Concealed:`` comment
    says what the recording hides) and its diagnosis in ``docs_dir/<c>/diagnosis.json``. The
    independent lab's cases (``docs_dir/independent-<case>/``, each with the lab's ``truth.json``
    whose ``concealed`` says what it hides) get a table of their own.
    """
    import json

    docs, truths = Path(docs_dir), Path(truth_dir)
    rows = [INDEX_HEADER]
    for c in cases:
        src = truths / f"truth-{c}.yaml"
        concealed = next((ln.split(":", 1)[1].strip() for ln in src.read_text().splitlines()
                          if ln.startswith("# Concealed:")), "?") if src.is_file() else "?"
        f = docs / c / "diagnosis.json"
        rows.append(_index_row(c, c, concealed, json.loads(f.read_text())) if f.is_file()
                    else f"| {c} | {concealed} | not run | | | | | |")
    lab = [INDEX_HEADER]
    for d in sorted(docs.glob(INDEPENDENT_PREFIX + "*/diagnosis.json"), key=lambda p: p.parent.name):
        truth = d.parent / "truth.json"
        concealed = json.loads(truth.read_text()).get("concealed", "?") if truth.is_file() else "?"
        lab.append(_index_row(d.parent.name[len(INDEPENDENT_PREFIX):], d.parent.name, concealed,
                              json.loads(d.read_text())))
    mid = [MID_HEADER]
    for d in sorted(docs.glob(MID_PREFIX + "*/diagnosis.json"), key=lambda p: p.parent.name):
        truth = d.parent / "truth.json"
        mid.append(_mid_row(d.parent.name[len(MID_PREFIX):], d.parent.name,
                            json.loads(truth.read_text()) if truth.is_file() else {}, json.loads(d.read_text())))
    out = docs / "README.md"
    atomic_write(out, "# ricecal diagnose: proof cases\n\n"
                 "Synthetic recordings (`ricecal synth campaigns/diagnose/truth-<case>.yaml`) whose physics is stated "
                 "nowhere in the recording, diagnosed with `ricecal diagnose runs/diagnose/rec-<case> --design "
                 "campaigns/diagnose/design.yaml` (`make diagnose-proof`). Bench rig: ~300 HWR clumps, 4.9 g, Ø15 mm "
                 "outlet 20 mm above the plate; 3 lab repeats, 3 simulation seeds a setting. A case with "
                 "`truth-<case>-check.yaml` also has a check recording (the same truth at another fill), passed as "
                 "`--check` and never fitted. What the cases show "
                 "and where diagnose is weak: [measurements](../measurements.md), \"Diagnose proof cases\".\n\n"
                 + "\n".join(rows) + "\n"
                 + ("" if len(lab) == 1 else
                    "\n## Recordings ricecal did not make\n\n"
                    "Made by the independent lab of `campaigns/independent/` (its own hand-written LIGGGHTS deck, "
                    "5-sphere clump, drop-out gate, pinhole camera and balance; it states the thousand-kernel weight "
                    "and leaves the gate unknown) and diagnosed with the same shipped design (`make "
                    "diagnose-independent`: `python campaigns/independent/lab.py <case> runs/independent/<case>`, "
                    "then `ricecal diagnose runs/independent/<case> --design campaigns/diagnose/design.yaml`). "
                    "Each folder holds the report and the lab's `truth.json`.\n\n"
                    + "\n".join(lab) + "\n")
                 + ("" if len(mid) == 1 else
                    "\n## The 16 g mid rig, where the observables speak\n\n"
                    "The independent lab's recordings at 16 g (a 50 mm tube, the outlet 25 mm above the plate, an 80 mm "
                    "funnel top; its base physics friction_rr 0.5, rolling_rr 0.015, near HWR's calibrated point), "
                    "diagnosed with `campaigns/diagnose/mid.yaml` (`make diagnose-mid`): calibrated to the AOR (12 views "
                    "of each simulated pile) and the outlet's steady discharge rate, the profile and the start-up mass "
                    "held out, every candidate probed at one seed. The calibrated frictions stand beside the lab's "
                    "truth.\n\n" + "\n".join(mid) + "\n")
                 + (lambda t: "\n" + t if t else "")(detection_summary(docs, (("bench", "null"),
                                                                              ("mid rig", MID_PREFIX + "null")))))
    return out
