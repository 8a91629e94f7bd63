"""HTML report of a calibration campaign (:mod:`ricecal.calibrate.chain`): a jinja2 template and
matplotlib figures saved as PNG next to ``report.html``.

Tables follow the paper's layout (Table 3 levels, Table 4 PB design and results, Table 5
effects, Table 6 steepest ascent, Table 7 CCD levels, Table 8 CCD design and results,
Table 9 ANOVA); figures: PB Pareto chart of standardized effects, steepest-ascent curve,
response-surface contours with the target iso-line and the chosen point, verification bars
against the physical AOR (Fig. 7 style). Every run that jammed, failed, timed out or was
retried is listed with what the analysis did about it.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import jinja2
import numpy as np
import pandas as pd
from markupsafe import Markup, escape
from scipy import stats

from ricecal import __version__
from ricecal.calibrate.analysis import format_p, monotone_fit
from ricecal.calibrate.joint import RESPONSE_WORDS, interval_text
from ricecal.calibrate.plan import interval_clause
from ricecal.calibrate.verdict import interval_words, replicates_to_resolve
from ricecal.calibrate.doe import PAPER_FACTORS
from ricecal.calibrate.spec import ADD_REPLICATES, AOR_RESPONSES
from ricecal.calibrate.truth import truth_lines
from ricecal.model.factors import FACTOR_BY_KEY, FACTOR_BY_SYMBOL
from ricecal.figures import plt, save_png
from ricecal.fileio import atomic_write

log = logging.getLogger(__name__)

TEMPLATE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>ricecal campaign {{ name }}</title>
<style>
body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:.6em 0 1.2em;font-size:.9em}
th,td{border-top:1px solid #999;border-bottom:1px solid #999;padding:.2em .6em;text-align:right}
th{background:#eee} caption{font-weight:bold;text-align:left;padding:.3em 0}
.note{background:#fff6d5;border-left:4px solid #e0b000;padding:.4em .8em;margin:.4em 0}
.stop{background:#fde0e0;border-left:4px solid #c00;padding:.4em .8em}
.ok{background:#e3f5e3;border-left:4px solid #393;padding:.4em .8em}
img{max-width:100%;border:1px solid #ddd;margin:.5em 0} code{background:#f3f3f3;padding:0 .2em}
</style></head><body>
<h1>Calibration campaign <code>{{ name }}</code></h1>
<p>Sample {{ sample }}, fill {{ fill_mass_g }} g, rig: {{ rig }}.<br>
Target AOR <b>{{ target }}&deg;</b> (<code>campaign.target_aor_deg</code>, the measured AOR to match); simulated
response: <code>{{ response }}</code>, {{ response_text }} (<code>campaign.response</code>). Seeds per design point: {{ seeds }} (response = mean AOR over
them). Held factors (not varied by a stage): the design's <code>factors:</code>, Table 3 means unless overridden.<br>
Runs: {{ counts.run_now }} run in this call, {{ counts.reused }} reused from the run store. Written by ricecal {{ version }} from the runs alone: the same runs give
the same file.</p>
{% if stopped %}<p class="stop"><b>The campaign stopped:</b> {{ stopped }}</p>{% endif %}
{% if partial %}<h2>Unfinished stage: {{ partial.stage }}</h2>
<p>{{ partial.done }} of {{ partial.total }} runs are in the run store; the stage's analysis follows when all are.</p>
{{ partial.table }}{% endif %}

<h2>Jammed, failed and retried runs</h2>
{% if problems is not none %}{{ problems }}{% else %}<p class="ok">Every run finished with an AOR; none was
excluded or retried.</p>{% endif %}

{% if s1 %}<h2>1. Plackett&ndash;Burman screening</h2>
{{ s1.levels }}{{ s1.design }}{{ s1.effects }}
<p>Selection rule: <b>{{ s1.rule }}</b>. Selected: <b>{{ s1.selected }}</b>.{% if s1.held %} Not screened, held at:
{{ s1.held }}.{% endif %}</p>
{% for n in s1.notes %}<p class="note">{{ n }}</p>{% endfor %}
{% if s1.sensitivity %}{{ s1.sensitivity }}{% endif %}
{% if s1.fig %}<img src="{{ s1.fig }}" alt="Pareto chart">{% endif %}{% endif %}

{% if s2 %}<h2>2. Steepest ascent</h2>{{ s2.table }}
<p>{% if s2.rule.startswith("pinned") %}CCD centred on step {{ s2.best }}, pinned by the campaign file (campaign.steepest_ascent.centre){% if s2.crossing %}; the monotone fit of the path's AOR crosses the target at step {{ s2.crossing }}{% endif %}; least relative error (Eq. 6) at step {{ s2.least }}{% elif s2.rule == "monotone" %}CCD centred on step {{ s2.best }}, nearest where the monotone fit of the path's AOR crosses the target{% if s2.crossing %} (step {{ s2.crossing }}){% endif %}; least relative error (Eq. 6) at step {{ s2.least }}{% else %}Least relative error (Eq. 6) at step {{ s2.best }}{% endif %}; CCD &minus;1 = step {{ s2.low }}, +1 = step {{ s2.high }}.
Factors not selected are held (here and in the CCD and verification) at: {{ s2.held }}.</p>
{% for n in s2.notes %}<p class="note">{{ n }}</p>{% endfor %}{{ s2.levels }}
{% if s2.fig %}<img src="{{ s2.fig }}" alt="steepest ascent">{% endif %}{% endif %}

{% if s3 %}<h2>3. Central composite design</h2>{{ s3.design }}{{ s3.anova }}
<p>R&sup2; = {{ s3.r2 }}, adjusted R&sup2; = {{ s3.r2adj }}, predicted R&sup2; = {{ s3.r2pred }}.<br>
Coded: <code>{{ s3.eq }}</code><br>Natural: <code>{{ s3.eq_nat }}</code></p>
{% for n in s3.notes %}<p class="note">{{ n }}</p>{% endfor %}{% endif %}

{% if s4 %}<h2>4. Solving for the target</h2>
<p class="{{ 'ok' if s4.reached else 'note' }}">{% if s4.reached %}The model reaches {{ target }}&deg; along a
curve of solutions ({{ s4.n_curve }} points{{ s4.extent }}): one AOR does not fix {{ s4.k }} factors. Chosen
by the rule <b>{{ s4.rule }}</b>{% else %}<b>Target not reached</b> inside the CCD box: {{ s4.rule }}{% endif %}:
{{ s4.point }} (model {{ s4.pred }}&deg;).</p>
{% if s4.joint %}<p>{{ s4.joint.n }} targets, one surface each from the same CCD runs, solved jointly: the point of
least chi-square (each target's misfit over its lab uncertainty and its surface's standard error, combined),
chi-square {{ s4.joint.chi2 }}{% if s4.joint.consistency %} (p {{ s4.joint.consistency }} that targets this far
apart are met by one point){% endif %}. The joint region is where chi-square stays within {{ s4.joint.threshold }}
of its least (95 %, one degree of freedom per factor); a factor's interval is the region's extent along it.</p>
{{ s4.joint.targets }}{{ s4.joint.intervals }}{% endif %}{% if s4.interval %}<p>Calibration interval: where the surface's 95 % confidence band of its fitted mean still holds the
target, the other factors at the chosen point: <b>{{ s4.interval }}</b>. The runs pin the solved factor
no closer than this, whatever digits the solution is written with.</p>{% endif %}
{% for n in s4.notes %}<p class="note">{{ n }}</p>{% endfor %}{% if s4.truth %}<h3>Beside the concealed truth</h3>{{ s4.truth.table }}
{% for n in s4.truth.lines %}<p>{{ n }}</p>{% endfor %}{% endif %}
{% if s3 and s3.fig %}<img src="{{ s3.fig }}" alt="response surface">{% endif %}{% endif %}

{% if s5 %}<h2>5. Verification</h2>{{ s5.table }}
<p><b>Verification: simulated AOR {{ s5.aors }}&deg; against the target {{ target }}&deg;; relative error
{{ s5.errs }} % (mean {{ s5.mean_err }} %, max {{ s5.max_err }} %; error of the mean AOR {{ s5.err_mean }} %).</b>
The model predicted {{ s5.pred }}&deg; at this point. Mean {{ s5.mean }}&deg;, 95 % interval of the mean
{{ s5.ci }} ({{ s5.n }} runs, Student t); front photograph {{ s5.front }}&deg;, azimuthal mean {{ s5.az }}&deg;.
{% if s5.needed %}An interval of the mean as narrow as the {{ s5.tol }} % criterion (&plusmn;{{ s5.tol_deg }}&deg;, 95 %)
takes about {{ s5.needed }} runs at this scatter (sd {{ s5.sd }}&deg; a run).{% endif %}</p>
{% if s5.added %}<p>{{ s5.added }}</p>{% endif %}{% if s5.verdict %}<p><b>The 3 % criterion on the mean: {{ s5.verdict }}.</b></p>{% endif %}{% if s5.front_verdict %}
<p>The paper's criterion on the front photograph's mean, beside it: {{ s5.front_verdict }}.</p>{% endif %}
{% if s5.targets %}{{ s5.targets }}<p><b>Every target met: {{ 'yes' if s5.targets_met else 'no' }}.</b></p>{% endif %}{% for n in s5.notes %}<p class="note">{{ n }}</p>{% endfor %}
{% if s5.fig %}<img src="{{ s5.fig }}" alt="verification">{% endif %}{% endif %}{% if s6 %}

<h2>6. Refinement (beyond the paper)</h2>
<p>{% if s6.because == 'unsettled' %}The verification's mean met the 3 % criterion, but with the seeds it may add
(<code>campaign.verification.max_replicates</code>, <code>futility</code>) its 95 % interval still reached across an edge of it: more
seeds at that point would not settle it, or were unlikely to. So its runs{% else %}The verification missed the 3 % criterion, so its runs{% endif %} joined the quadratic fit as data, the target
was solved again inside the CCD box by the same rule and the new point verified on new seeds, up to
{{ s6.refine }} round(s) (<code>campaign.verification.refine</code>). Round 1 is the verification above.</p>
{{ s6.rounds }}
{% if s6.table %}{{ s6.table }}
<p><b>After {{ s6.n }} refinement round(s): mean {{ s6.mean }}&deg;, 95 % interval of the mean {{ s6.ci }}
({{ s6.n_runs }} runs); error of the mean {{ s6.err_mean }} % (the refitted model predicted {{ s6.pred }}&deg;);
front photograph {{ s6.front }}&deg;, azimuthal mean {{ s6.az }}&deg;.</b></p>
{% if s6.verdict %}<p><b>The 3 % criterion on the mean: {{ s6.verdict }}.</b></p>{% endif %}{% endif %}
{% for n in s6.notes %}<p class="note">{{ n }}</p>{% endfor %}
{% if s6.fig %}<img src="{{ s6.fig }}" alt="refinement">{% endif %}{% endif %}
[[ADAPTIVE]]
</body></html>
"""


def _html(df: pd.DataFrame, caption: str, digits: int = 4) -> Markup:
    def fmt(v):
        return f"{v:.{digits}g}" if abs(v) >= 1e-3 or v == 0 else f"{v:.3e}"
    html = df.to_html(index=False, na_rep="\u2014", float_format=fmt, escape=True, border=0)
    i = html.index(">") + 1
    return Markup(html[:i] + f"<caption>{escape(caption)}</caption>" + html[i:])


def _name(sym_or_key: str) -> str:
    info = FACTOR_BY_SYMBOL.get(sym_or_key) or FACTOR_BY_KEY[sym_or_key]
    return f"{info.symbol} {info.key}"


def _aor_cols(t: pd.DataFrame) -> dict:
    front = {"front view / deg": t["aor_front_deg"], "front sd": t["aor_front_sd"]} if "aor_front_deg" in t else {}
    return {"AOR / deg": t["aor_deg"], "sd": t["aor_sd"], **front,
            "runs ok": [f"{a}/{b}" for a, b in zip(t.n_ok, t.n_runs)], "status": t["status"]}


def pareto_png(pb, alpha: float, selected: list[str], path: Path) -> str:
    t = pb.table.assign(std=pb.table["t"].abs()).sort_values("std")
    fig, ax = plt.subplots(figsize=(7, 0.45 * len(t) + 1.5))
    sel = {FACTOR_BY_KEY[k].symbol for k in selected}
    ax.barh([_name(s) for s in t["factor"]], t["std"], color=["#c33" if s in sel else "#88a" for s in t["factor"]])
    if pb.df_resid > 0:
        tc = stats.t.ppf(1 - alpha / 2, pb.df_resid)
        ax.axvline(tc, color="k", ls="--", lw=1)
        ax.text(tc, -0.9, f" t = {tc:.2f} (p = {alpha:g}, {pb.df_resid} df)", va="center", fontsize=8)
        ax.set_ylim(-1.3, len(t) - 0.4)
    ax.set_xlabel("standardized effect |t|")
    ax.set_title(f"Pareto chart of PB effects on the AOR ({pb.n_runs} runs; red: selected)")
    return save_png(fig, path).name


def ascent_png(points: pd.DataFrame, runs: pd.DataFrame, target: float, moving: list[str], s: dict,
               path: Path) -> str:
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.axvspan(s["low_step"], s["high_step"], color="#fde9c8", label="bracket (CCD -1..+1)")
    ax.errorbar(points["step"], points["aor_deg"], yerr=points["aor_sd"].fillna(0), fmt="o-", capsize=3,
                label="mean AOR over seeds")
    ok = runs[runs["status"] == "ok"]
    step_of = dict(zip(points["run"], points["step"]))
    ax.plot(ok["point"].map(step_of), ok["aor_deg"], "k.", alpha=0.4, label="single runs")
    ax.axhline(target, color="r", ls="--", label=f"target {target:g} deg")
    have = points.dropna(subset=["aor_deg"])
    if s.get("centre_rule") == "monotone" and len(have) > 1:     # the fit that placed the CCD
        ax.plot(have["step"], monotone_fit(have["aor_deg"]), "g-", lw=1.5,
                alpha=0.7, label="monotone fit (CCD centre)")
        if s.get("crossing_step") is not None:
            ax.plot([s["crossing_step"]], [target], "gx", ms=9)
    ax.set_xticks(points["step"])
    ax.set_xticklabels([f"{int(r.step)}\n" + "\n".join(f"{r[k]:.4g}" for k in moving)
                        for _, r in points.iterrows()], fontsize=8)
    ax.set_xlabel("step (" + ", ".join(moving) + ")")
    ax.set_ylabel("AOR / deg")
    ax.set_title("Steepest ascent")
    ax.legend(fontsize=8)
    return save_png(fig, path).name


def _joint_context(c: dict) -> dict:
    """Section 4 with several targets: each target beside its surface at the joint solution, and
    each factor's interval (the joint region's projection)."""
    j = c["joint"]
    rows = [{"target": RESPONSE_WORDS[t["response"]], "lab value": t["value"], "uncertainty": t["uncertainty"],
             "unit": t["unit"], "from": t["source"], "surface at the solution": j["predicted"][t["response"]]["mean"],
             "its se": j["predicted"][t["response"]]["se"], "z": j["predicted"][t["response"]]["z"],
             "surface R²": c["surfaces"][t["response"]]["r_squared"],
             "surface p": c["surfaces"][t["response"]]["model_p"]} for t in j["targets"]]
    ivs = pd.DataFrame([{"factor": k, "solution": iv["value"], "low": iv["low"], "high": iv["high"],
                         "interval": interval_text(iv), "share of the CCD box / %": 100 * iv["width_share"]}
                        for k, iv in j["intervals"].items()])
    return {"targets": _html(pd.DataFrame(rows), "Targets and their surfaces at the joint solution"),
            "intervals": _html(ivs, f"Joint {j['level'] * 100:.0f} % region, projected on each factor"),
            "chi2": f"{j['chi2_min']:.2f}", "threshold": f"{j['threshold']:.2f}",
            "consistency": None if j["consistency_p"] is None else format_p(j["consistency_p"]),
            "n": len(j["targets"])}


def _truth_context(t: dict) -> dict:
    """Section 4 of a proof case: each calibrated factor's truth beside the answer and the AOR alone's."""
    rows = [{"factor": k, "truth": r["truth"], "answer": r["answer"],
             "interval": f"{r['low']:.4g} to {r['high']:.4g}" if "low" in r else "",
             "truth inside": ("yes" if r["inside_interval"] else "NO") if "inside_interval" in r else "",
             "answer - truth / % of the box": 100 * r["error_box"], "the AOR alone": r["aor_only"],
             "AOR alone - truth / % of the box": 100 * r["aor_only_error_box"]} for k, r in t["factors"].items()]
    return {"table": _html(pd.DataFrame(rows), "The concealed truth beside the answer"), "lines": truth_lines(t)}


def _targets_table(targets: list | None) -> Markup | None:
    """Section 5 with several targets: each target against the verification runs."""
    if not targets:
        return None
    d = pd.DataFrame([{"target": RESPONSE_WORDS[t["response"]], "lab value": t["value"], "uncertainty": t["uncertainty"],
                       "unit": t["unit"], "verification mean": t["mean"], "its se": t["se"], "runs": t["n"],
                       "z": t["z"], "met": "yes" if t["met"] else "NO"} for t in targets])
    return _html(d, "Every target at the verification (met: |z| <= 1.96 with both uncertainties)")


def surface_png(fit, points: pd.DataFrame, chosen: dict, curve: pd.DataFrame | None, target: float,
                path: Path, region: pd.DataFrame | None = None, truth: dict | None = None) -> str:
    fl = fit.factor_levels()
    syms = list(fit.factors)
    lin = fit.coefficients.set_index("term")["coef"]
    a, b = sorted(sorted(syms, key=lambda s: -abs(lin[s]))[:2], key=syms.index)
    ext = 1.06 * max(1.0, float(np.abs(points[[a, b]].to_numpy(float)).max()))
    g = np.linspace(-ext, ext, 121)
    A, B = np.meshgrid(g, g)
    X = np.zeros((A.size, len(syms)))
    for j, s in enumerate(syms):
        X[:, j] = A.ravel() if s == a else B.ravel() if s == b else chosen["coded"][s]
    Z = fit.predict(X).reshape(A.shape)
    ua, ub = fl[a].to_natural(A), fl[b].to_natural(B)
    fig, ax = plt.subplots(figsize=(7, 5.5))
    cs = ax.contourf(ua, ub, Z, levels=14, cmap="viridis")
    fig.colorbar(cs, ax=ax, label="model AOR / deg")
    ax.contour(ua, ub, Z, levels=cs.levels, colors="w", linewidths=0.3)
    if Z.min() < target < Z.max():
        iso = ax.contour(ua, ub, Z, levels=[target], colors="r", linewidths=2.5)
        ax.clabel(iso, fmt=f"target {target:g}", fontsize=8)
    if curve is not None and len(syms) == 2:
        ax.plot(curve[fl[a].key], curve[fl[b].key], "r.", ms=2, label="solutions (model = target)")
    if region is not None and len(syms) == 2:   # the joint region of several targets
        m = int(round(np.sqrt(len(region))))
        R = region.sort_values([a, b])
        RA, RB = (fl[s_].to_natural(R[s_].to_numpy(float).reshape(m, m)) for s_ in (a, b))
        inside = R["inside"].to_numpy(float).reshape(m, m)
        ax.contourf(RA, RB, inside, levels=[0.5, 1.5], colors="orange", alpha=0.25)
        ax.contour(RA, RB, inside, levels=[0.5], colors="orange", linewidths=2)
        ax.plot([], [], color="orange", lw=2, label="joint 95 % region of the targets")
    ax.plot(points[fl[a].key], points[fl[b].key], "ko", ms=4, label="CCD points")
    ax.plot([chosen["natural"][fl[a].key]], [chosen["natural"][fl[b].key]], "*", color="orange", ms=16,
            mec="k", label=f"chosen (model {chosen['predicted']:.2f} deg)")
    if truth is not None:   # a proof case's concealed truth
        ax.plot([truth["factors"][fl[a].key]["truth"]], [truth["factors"][fl[b].key]["truth"]], "P", color="w",
                ms=13, mec="k", label="concealed truth")
        ao = truth["aor_only"]["natural"]
        ax.plot([ao[fl[a].key]], [ao[fl[b].key]], "X", color="r", ms=11, mec="k", label="the AOR alone's answer")
    ax.set_xlabel(fl[a].key)
    ax.set_ylabel(fl[b].key)
    other = [s for s in syms if s not in (a, b)]
    ax.set_title("Response surface" + (f" (slice at {', '.join(fl[s].key for s in other)} of the chosen point)"
                                       if other else "") + ("" if chosen["reached"] else ": target NOT reached"))
    ax.legend(fontsize=8, loc="best")
    return save_png(fig, path).name


def verification_png(points: pd.DataFrame, target: float, label: str, path: Path) -> str:
    ok = points[points["n_ok"] > 0]
    names = ["target"] + [f"sim {int(r)}" for r in ok["replicate"]] + ["sim mean"]
    vals = [target] + ok["aor_deg"].tolist() + [ok["aor_deg"].mean()]
    fig, ax = plt.subplots(figsize=(7, 4))
    bars = ax.bar(names, vals, color=["#555"] + ["#4a8"] * len(ok) + ["#2a6"],
                  yerr=[0] * (len(vals) - 1) + [ok["aor_deg"].std(ddof=1) if len(ok) > 1 else 0], capsize=4)
    for bar, v in zip(bars[1:], vals[1:]):
        ax.text(bar.get_x() + bar.get_width() / 2, v, f"{v:.2f}\n{100 * abs(v - target) / target:.2f} %",
                ha="center", va="bottom", fontsize=8)
    ax.text(bars[0].get_x() + bars[0].get_width() / 2, target, f"{target:.2f}", ha="center", va="bottom", fontsize=8)
    ax.set_ylim(0, max(vals) * 1.25)
    ax.set_ylabel("AOR / deg")
    ax.set_title(f"Verification of {label}: simulated vs target AOR (relative error, Eq. 6)")
    return save_png(fig, path).name


def _problems(problems: list[dict]) -> Markup | None:
    if not problems:
        return None
    rows = []
    for p in problems:
        first = {"jammed": "jammed first", "failed": "blew up first"}.get(p.get("first_status"), "")
        how = (f"the retry with {p['taps']} taps" if p.get("first_status") == "jammed"
               else f"the retry at time step {p.get('dt_fraction')} t_R")
        if p["status"] == "ok":
            action = f"{first}; ok after {how}: used"
        else:
            action = (f"{first}, {p['status']} again after {how}: " if p["retried"] else f"{p['status']}: ") + \
                     f"excluded from the {p['stage']} analysis (the point's mean uses its other seeds, if any)"
        rows.append({"stage": p["stage"], "point": p["point"], "seed": p["seed"], "status": p["status"],
                     "taps": p["taps"], "what the analysis did": action, "error": p["error"],
                     "run directory": p["run_dir"]})
    return _html(pd.DataFrame(rows), "Runs that jammed, failed, timed out or were retried")


def verification_spread(s: dict, target: float, tol_pct: float = 3.0) -> dict:
    """The verification's mean, 95 % interval, front and azimuthal means, and the runs needed.

    ``needed`` is the replicate count whose 95 % interval of the mean (Student t) narrows to
    ``tol_pct`` of the target at the observed run-to-run sd (empty with fewer than 2 runs).
    """
    from ricecal.calibrate.report_adaptive import format_interval

    ci = s.get("interval") or {}
    f = lambda d: f"{d['mean']:.2f}" if d and np.isfinite(d.get("mean", np.nan)) else "n/a"  # noqa: E731
    tol = tol_pct / 100 * target
    sd = ci.get("sd", np.nan)
    needed = replicates_to_resolve(sd, tol)
    return {"mean": f(ci), "ci": format_interval(ci), "n": ci.get("n", 0), "front": f(s.get("front")),
            "az": f(s.get("azimuthal")), "needed": needed, "tol": f"{tol_pct:g}", "tol_deg": f"{tol:.2f}",
            "sd": f"{sd:.2f}" if np.isfinite(sd) else "n/a"}


def _refinement_context(s: dict, spec, label: str, out: Path) -> dict:
    """The report's refinement section: the rounds side by side, the last round's runs and verdict."""
    names = {"round": "Round", "predicted_aor_deg": "model / deg", "n": "runs", "mean_aor_deg": "mean AOR / deg",
             "ci_low": "95 % low / deg", "ci_high": "95 % high / deg",
             "rel_error_of_mean_pct": "error of the mean / %", "passed": "3 % met"}
    rounds = pd.DataFrame([{names.get(k, k): ("yes" if v else "no") if k == "passed" else v
                            for k, v in r.items() if k != "seeds"} for r in s["rounds"]])
    ctx = {"refine": spec.refine, "notes": s.get("notes", []), "n": s.get("refined_rounds", 0),
           "because": s.get("because", "missed"),
           "rounds": _html(rounds, "Verification rounds: the point, the model's prediction there and the runs' mean")}
    t = s.get("table")
    if "mean_aor_deg" in s and t is not None and len(t):
        d = pd.DataFrame({"Round": t["round"], "Replicate": t["replicate"], "seed": t["seed"],
                          "AOR / deg": t["aor_deg"], "Relative error / %": t["rel_error_pct"], "status": t["status"]})
        ctx.update({"table": _html(d, "Refinement runs (other seeds)"), "err_mean": f"{s['rel_error_of_mean_pct']:.2f}",
                    "pred": f"{s['predicted_aor_deg']:.2f}", "n_runs": len(s["aor_deg"]),
                    **{k: v for k, v in verification_spread(s, spec.target).items() if k in ("mean", "ci", "front", "az")},
                    "verdict": (s.get("verdict") or {}).get("sentence"),
                    "fig": verification_png(t[t["round"] == t["round"].max()], spec.target, label,
                                            out / "refinement.png")})
    return ctx


def write_report(out: Path, design, spec, stages: dict[str, dict], problems: list[dict], counts: dict,
                 stopped: str | None, comparison: pd.DataFrame | None = None) -> Path:
    """Write ``out/report.html`` and its PNG figures; returns the HTML path.

    ``comparison`` (:func:`ricecal.calibrate.adaptive.compare_strategies`) adds the side-by-side table
    of the chain and the adaptive mode.
    """
    from ricecal.calibrate.report_adaptive import SECTION, adaptive_context

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ctx: dict[str, Any] = {
        "name": design.name, "sample": f"{design.sample.label} ({design.sample.grain.length_mm:g} x "
        f"{design.sample.grain.width_mm:g} x {design.sample.grain.thickness_mm:g} mm, "
        f"{design.sample.spheres_per_grain} spheres)", "fill_mass_g": f"{design.fill_mass_g:g}",
        "rig": ", ".join(f"{k} {v:g}" for k, v in design.rig.as_dict().items() if isinstance(v, (int, float))),
        "target": f"{spec.target:g}", "seeds": list(design.seeds), "response": spec.response,
        "response_text": AOR_RESPONSES[spec.response], "counts": counts, "stopped": stopped,
        "version": __version__, "problems": _problems(problems)}
    for name, st in stages.items():
        r = st.get("runs")
        if st.get("stopped") and st.get("not_run") and r is not None:
            cols = ["point", "seed", "status", *[f.key for f in PAPER_FACTORS], "aor_deg", "aor_azimuthal_deg",
                    "pile_height_mm", "discharge_rate_g_s", "wall_time_s"]
            ctx["partial"] = {"stage": name, "done": int((r["status"] != "not run yet").sum()), "total": len(r),
                              "table": _html(r[[c for c in cols if c in r]], f"{name}: runs so far")}
    s = stages.get("screening")
    if s and "pb" in s:
        t, pb = s["table"], s["pb"]
        syms = [FACTOR_BY_KEY[k].symbol for k in s["factors"]]
        lv = pd.DataFrame([{"Symbol": FACTOR_BY_KEY[k].symbol, "Parameter": FACTOR_BY_KEY[k].description,
                            "unit": FACTOR_BY_KEY[k].unit, "-1": lo, "+1": hi} for k, (lo, hi) in s["levels"].items()])
        d = pd.DataFrame({"Number": t["run"], **{x: t[x].astype(int) for x in syms}, **_aor_cols(t)})
        e = pd.DataFrame({"Parameter": [_name(x) for x in pb.table["factor"]], "Effect": pb.table["effect"].round(3),
                          "Sum of squares": pb.table["ss"].round(2), "P value": [format_p(p) for p in pb.table["p"]]})
        sens = s.get("sensitivity")
        ctx["s1"] = {"levels": _html(lv, "Table 3 - screened factors and PB levels"),
                     "design": _html(d, f"Table 4 - PB design ({s['generator']}) and results"),
                     "effects": _html(e, f"Table 5 - significance analysis (R^2 {pb.r_squared:.4f}, residual df "
                                         f"{pb.df_resid}); ** P<0.01, * P<0.05"),
                     "rule": s["rule"], "selected": ", ".join(s["selected"]), "notes": s["notes"],
                     "held": ", ".join(f"{k} {v:g}" for k, v in s["held"].items()),
                     "sensitivity": None if sens is None else _html(sens, "Effects without the excluded runs, and "
                                                                   "if they had given the lowest / highest observed AOR"),
                     "fig": pareto_png(pb, spec.alpha, s["selected"], out / "pareto.png")}
    s = stages.get("steepest_ascent")
    if s and "best_step" in s:
        t = s["table"]
        d = pd.DataFrame({"Number": t["step"], **{k: t[k] for k in s["moving"]}, **_aor_cols(t),
                          "Relative error / %": t["rel_error_pct"]})
        lv = pd.DataFrame([{"Factor": _name(k), "-1": lo, "+1": hi} for k, (lo, hi) in s["ccd_levels"].items()])
        ctx["s2"] = {"table": _html(d, "Table 6 - steepest ascent design and results"),
                     "levels": _html(lv, "Table 7 - CCD factor levels"), "best": s["best_step"],
                     "rule": s.get("centre_rule", "least_error"), "least": s.get("least_error_step"),
                     "crossing": None if s.get("crossing_step") is None else f"{s['crossing_step']:.2f}",
                     "low": s["low_step"], "high": s["high_step"], "notes": s["notes"],
                     "held": ", ".join(f"{k} {v:g}" for k, v in s["held"].items()),
                     "fig": ascent_png(t, s["runs"], spec.target, s["moving"], s, out / "steepest_ascent.png")}
    s = stages.get("ccd")
    if s and "fit" in s:
        t, fit = s["table"], s["fit"]
        syms = list(fit.factors)
        keys = [FACTOR_BY_SYMBOL[x].key for x in syms]
        d = pd.DataFrame({"Number": t["run"], "type": t["point_type"], **{x: t[x] for x in syms},
                          **{k: t[k] for k in keys}, **_aor_cols(t)})
        an = fit.anova.assign(P=[format_p(p) for p in fit.anova["p"]])[["source", "df", "ss", "ms", "F", "P"]]
        an.columns = ["Source", "Degree of freedom", "Sum of squares", "Mean square", "F", "P value"]
        nat = fit.natural_coefficients()
        eq_nat = "AOR = " + " ".join(f"{'+' if c >= 0 else '-'} {abs(c):.4g}{'' if n == 'Intercept' else ' ' + n}"
                                     for n, c in zip(nat["term"], nat["coef"])).lstrip("+ ")
        ctx["s3"] = {"design": _html(d, f"Table 8 - CCD design (alpha {s.get('alpha')}) and results"),
                     "anova": _html(an, "Table 9 - ANOVA, Type III sums of squares"),
                     "r2": f"{fit.r_squared:.4f}", "r2adj": f"{fit.r_squared_adj:.4f}",
                     "r2pred": f"{fit.r_squared_pred:.4f}", "eq": fit.equation(), "eq_nat": eq_nat,
                     "notes": s["notes"], "fig": None}
        c = stages.get("target")
        if c and "natural" in c:
            curve = c["table"] if c["reached"] and "joint" not in c else None
            ctx["s3"]["fig"] = surface_png(fit, t, c, curve, spec.target, out / "response_surface.png",
                                           region=c.get("region"), truth=c.get("truth"))
    c = stages.get("target")
    if c and "natural" in c:
        ext = ""
        if c["reached"]:
            ext = "; " + ", ".join(f"{k} {c['table'][k].min():.4g}..{c['table'][k].max():.4g}" for k in c["natural"])
        ctx["s4"] = {"reached": c["reached"], "rule": c["rule"], "notes": c["notes"], "k": len(c["natural"]),
                     "n_curve": len(c["table"]), "extent": ext, "pred": f"{c['predicted']:.3f}",
                     "point": ", ".join(f"{k} = {v:.4g}" for k, v in c["natural"].items()),
                     "interval": interval_words(c.get("interval"))}
        if "joint" in c:
            ctx["s4"]["joint"] = _joint_context(c)
        if c.get("truth"):
            ctx["s4"]["truth"] = _truth_context(c["truth"])
    s = stages.get("verification")
    if s and "mean_aor_deg" in s:
        t = s["table"]
        d = pd.DataFrame({"Replicate": t["replicate"], "seed": t["seed"], "AOR / deg": t["aor_deg"],
                          "Relative error / %": t["rel_error_pct"], "status": t["status"]})
        ctx["s5"] = {"table": _html(d, "Verification runs at the chosen point (other seeds)"),
                     "aors": ", ".join(f"{x:.2f}" for x in s["aor_deg"]),
                     "errs": ", ".join(f"{x:.2f}" for x in s["rel_error_pct"]),
                     "mean_err": f"{s['mean_rel_error_pct']:.2f}", "max_err": f"{s['max_rel_error_pct']:.2f}",
                     "err_mean": f"{s['rel_error_of_mean_pct']:.2f}", "pred": f"{s['predicted_aor_deg']:.2f}",
                     "notes": s["notes"], **verification_spread(s, spec.target),
                     "verdict": (s.get("verdict") or {}).get("sentence"),
                     "front_verdict": (s.get("front_verdict") or {}).get("sentence"),
                     "targets": _targets_table(s.get("targets")), "targets_met": s.get("targets_met"),
                     "added": None if not s.get("max_replicates") else
                     (f"{len(s['seeds_added'])} seed(s) were added to the {spec.replicates} planned "
                      f"(campaign.verification.max_replicates {s['max_replicates']}, {ADD_REPLICATES} at a time while "
                      "the 95 % interval of the mean reached across an edge of the criterion): "
                      f"{len(s['seeds'])} runs in all; the interval "
                      + interval_clause(s) + "."),
                     "fig": verification_png(t, spec.target, design.sample.label, out / "verification.png")}
    s = stages.get("refinement")
    if s and "rounds" in s:
        ctx["s6"] = _refinement_context(s, spec, design.sample.label, out)
    a = stages.get("adaptive")
    if a and "history" in a:
        ctx["ad"] = adaptive_context(a, spec, out, _html, stages.get("target"))
    if comparison is not None and len(comparison) > 1:   # one strategy alone is the verification above
        ctx["cmp"] = _html(comparison, "Strategies side by side (verification at each strategy's answer)")
        adaptive = comparison["strategy"].astype(str).str.startswith("adaptive").any()
        ctx["cmp_title"] = ("Chain against adaptive, same campaign" if adaptive else
                            "The chain with and without its refinement")
    env = jinja2.Environment(autoescape=True, undefined=jinja2.ChainableUndefined)
    html = env.from_string(TEMPLATE.replace("[[ADAPTIVE]]", SECTION)).render(**ctx)
    path = out / "report.html"
    atomic_write(path, html)
    return path
