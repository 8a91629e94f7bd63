"""The adaptive-calibration part of the campaign report: tables, the surrogate map and the
side-by-side comparison with the paper's chain (used by :func:`ricecal.calibrate.report.write_report`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import numpy as np
import pandas as pd
from markupsafe import Markup

from ricecal.calibrate.spec import SECOND_RESPONSES
from ricecal.figures import plt, save_png

SECTION = """
{% if ad %}<h2>6. Adaptive calibration (<code>strategy: {{ ad.strategy }}</code>)</h2>
{% if ad.second %}<p>Searched box: {{ ad.box }}. Targets: AOR <b>{{ target }}&deg;</b> &plusmn; {{ ad.tol0 }}, and
<b>{{ ad.second }} = {{ ad.t1 }} {{ ad.unit }}</b> &plusmn; {{ ad.tol1 }} (<code>campaign.adaptive.second_response</code>):
two responses fix the two-factor answer where one AOR leaves a curve.
{% else %}<p>Searched box: {{ ad.box }}. Target: AOR <b>{{ target }}&deg;</b> &plusmn; {{ ad.tol0 }}. There is no
second measured response, so one AOR leaves a curve of answers; the search aims at the point of that curve that
the chain's rule names, <b>{{ ad.rule }}</b> (<code>campaign.choose.closest_to</code>), so both strategies aim at the
same point. The figure shows the surrogate's curve beside the chain's.
{% endif %}Budget {{ ad.budget }} simulations,
verification included; used <b>{{ ad.sims }}</b>. Surrogates: Gaussian processes (Matérn 5/2, per-factor length
scales, white noise for the seed scatter); the next point is the surrogate's answer, or an exploration when that
point was already simulated (rules: <code>ricecal.calibrate.adaptive</code>).</p>
{{ ad.points }}{{ ad.history }}
{% for n in ad.notes %}<p class="note">{{ n }}</p>{% endfor %}
{% if ad.ver %}{{ ad.ver }}<p class="{{ 'ok' if ad.success else 'note' }}"><b>Adaptive verification:</b>
AOR {{ ad.aors }}&deg; (mean {{ ad.mean_aor }}&deg;, 95 % interval of the mean {{ ad.ci }}; error of the mean
{{ ad.err }} %, max replicate {{ ad.max_err }} %; azimuthal mean {{ ad.az }}&deg;){% if ad.second %};
{{ ad.second }} {{ ad.sec_mean }} {{ ad.unit }} (error {{ ad.sec_err }} %){% endif %}.
{{ 'Within tolerance.' if ad.success else 'NOT within tolerance.' }}{% if ad.verdict %}
The 3 % criterion on the mean: {{ ad.verdict }}.{% endif %}</p>{% endif %}
{% if ad.fig %}<img src="{{ ad.fig }}" alt="adaptive surrogate map">{% endif %}{% endif %}
{% if cmp %}<h2>{{ cmp_title }}</h2>{{ cmp }}
<p>Simulations count every run, jam retries and verification included. The chain's answer lies on its AOR
iso-curve, chosen by <code>campaign.choose</code>{% if ad.second %}; its second-response error shows whether that
choice agrees with the second measurement{% endif %}.</p>{% endif %}
"""


def format_interval(ci: dict | None) -> Markup:
    """``low..high° (±half)`` of a :func:`ricecal.calibrate.verdict.mean_interval` result, as HTML."""
    if not ci or not np.isfinite(ci.get("ci_low", np.nan)):
        return Markup("n/a (fewer than 2 runs)")
    return Markup(f"{ci['ci_low']:.2f}..{ci['ci_high']:.2f}&deg; (&plusmn;{ci['ci_half']:.2f}&deg;)")


def surrogate_png(models, points: pd.DataFrame, factors, targets, ver: dict | None, second: str | None,
                  path: Path, tols=None, chain_target: dict | None = None, reference: dict | None = None) -> str | None:
    """Surrogate mean over a 2-factor box: target iso-lines, simulated points, verified points.

    With one response (``second`` None) the AOR tolerance band, the reference of
    ``campaign.choose.closest_to`` and, when the chain's CCD spans the same two factors, the
    chain's target curve and chosen point are drawn too.
    """
    if len(factors) != 2:
        return None
    g = np.linspace(-1, 1, 81)
    xx, yy = np.meshgrid(g, g)
    grid = np.column_stack([xx.ravel(), yy.ravel()])
    f0, f1 = factors
    nat = lambda f, c: f.low + (np.asarray(c) + 1) / 2 * (f.high - f.low)  # noqa: E731
    X, Y = nat(f0, xx), nat(f1, yy)
    fig, ax = plt.subplots(figsize=(6.4, 5.0))
    z0 = models[0].predict(grid)[0].reshape(xx.shape)
    cs = ax.contourf(X, Y, z0, 14, cmap="viridis")
    fig.colorbar(cs, ax=ax, label="surrogate AOR / deg")
    ax.contour(X, Y, z0, [targets[0]], colors="w", linewidths=2)
    ax.plot([], [], "w-", lw=2, label=f"AOR = {targets[0]:g} deg (surrogate)")
    if second is not None:
        z1 = models[1].predict(grid)[0].reshape(xx.shape)
        ax.contour(X, Y, z1, [targets[1]], colors="tab:orange", linewidths=2, linestyles="--")
        ax.plot([], [], "--", color="tab:orange", lw=2,
                label=f"{second} = {targets[1]:g} {SECOND_RESPONSES[second]}")
    else:
        if tols:
            ax.contour(X, Y, z0, [targets[0] - tols[0], targets[0] + tols[0]], colors="w", linewidths=0.8,
                       linestyles=":")
            ax.plot([], [], "w:", lw=0.8, label=f"± {tols[0]:.2f} deg")
        for k, v in ((reference or {}).get("closest_to") or {}).items():
            if k == f0.key:
                ax.axvline(v, color="tab:pink", lw=1, ls="--", label=f"choose.closest_to {k} = {v:g}")
            elif k == f1.key:
                ax.axhline(v, color="tab:pink", lw=1, ls="--", label=f"choose.closest_to {k} = {v:g}")
        c = chain_target or {}
        curve = c.get("table") if c.get("reached") else None
        if curve is not None and set(c.get("natural", {})) == {f0.key, f1.key}:
            for _, part in curve.groupby("branch"):
                part = part.sort_values(f0.key)
                ax.plot(part[f0.key], part[f1.key], color="tab:orange", lw=2, ls="--")
            ax.plot([], [], "--", color="tab:orange", lw=2, label="chain: CCD surface = target")
        if c.get("natural") and {f0.key, f1.key} <= set(c["natural"]):
            ax.plot(c["natural"][f0.key], c["natural"][f1.key], "s", color="tab:orange", ms=9, mec="k",
                    label="chain's chosen point")
    search = points[points["stage"] == "adaptive"]
    for r in search.itertuples():
        ax.plot(getattr(r, f0.key), getattr(r, f1.key), "o", color="k" if r.kind == "start" else "tab:red", ms=5)
        ax.annotate(str(r.run), (getattr(r, f0.key), getattr(r, f1.key)), fontsize=7, color="w",
                    xytext=(3, 3), textcoords="offset points")
    if ver:
        ax.plot(ver["point"][f0.key], ver["point"][f1.key], "*", color="tab:orange", ms=16, mec="k",
                label="adaptive: verified point")
    ax.set_xlim(f0.low, f0.high)
    ax.set_ylim(f1.low, f1.high)
    ax.set_xlabel(f0.key)
    ax.set_ylabel(f1.key)
    ax.legend(loc="upper right", fontsize=7, framealpha=0.8)
    ax.set_title("adaptive search: start (black), proposals (red)")
    return save_png(fig, path).name


def adaptive_context(stage: dict, spec, out: Path, html: Callable[[pd.DataFrame, str], Any],
                     chain_target: dict | None = None) -> dict:
    """Template context of the adaptive section (``chain_target``: the chain's ``target`` stage)."""
    a, ad = stage, spec.adaptive
    pts = a["table"]
    two = ad.second is not None
    unit = SECOND_RESPONSES[ad.second] if two else ""
    cols = ["run", "stage", "iteration", "kind", *[f.key for f in ad.factors], "aor_deg",
            *([ad.second] if two else ["aor_azimuthal_deg"]), "n_ok", "status"]

    def row(h: dict) -> dict:
        r = {"iteration": h["iteration"], "data": h["n_data"], "sims before": h["sims_so_far"],
             "best point": ", ".join(f"{k} {v:.4g}" for k, v in h["best_natural"].items()),
             "AOR model / deg": f"{h['best_pred'][0]:.2f} ± {h['best_sd'][0]:.2f}"}
        if two:
            r[f"{ad.second} model"] = f"{h['best_pred'][1]:.3g} ± {h['best_sd'][1]:.2g}"
        return {**r, "misfit J": h["best_misfit"], "decision": h["decision"]}
    hist = pd.DataFrame([row(h) for h in a["history"]])
    ref = (a.get("reference") or {}).get("closest_to") or {}
    ctx = {"strategy": spec.strategy, "box": ", ".join(f"{k} {lo:g}..{hi:g}" for k, (lo, hi) in a["box"].items()),
           "second": ad.second, "unit": unit, "t1": f"{ad.second_target:g}" if two else "",
           "rule": ("closest to " + ", ".join(f"{k} = {v:g}" for k, v in ref.items())) if ref else
                   "closest to the centre of the searched box",
           "tol0": f"{a['tolerances'][0]:.3g} deg ({ad.tol_pct:g} %)",
           "tol1": f"{a['tolerances'][1]:.3g} {unit} ({ad.second_tol_pct:g} %)" if two else "",
           "budget": ad.budget, "sims": a["simulations"], "notes": a["notes"],
           "points": html(pts[[c for c in cols if c in pts]], "Adaptive design points (one row per point; "
                          "response = mean over its ok runs)"),
           "history": html(hist, "Surrogate refits: best point, its model values (mean ± latent sd) and the decision")}
    v = a.get("verification")
    if v and v.get("n_ok"):
        vt = pd.DataFrame({"seed": v["seeds"][:len(v["aor_deg"])], "AOR / deg": v["aor_deg"],
                           "Relative error / %": v["rel_error_pct"]})
        if two:
            vt.insert(2, f"{ad.second} / {unit}", v["second"])
        ctx.update(ver=html(vt, "Adaptive verification runs (verification seeds)"), success=v["success"],
                   aors=", ".join(f"{x:.2f}" for x in v["aor_deg"]), mean_aor=f"{v['mean_aor_deg']:.2f}",
                   err=f"{v['rel_error_of_mean_pct']:.2f}", max_err=f"{v['max_rel_error_pct']:.2f}",
                   ci=format_interval(v.get("interval")),
                   az=f"{(v.get('azimuthal') or {}).get('mean', float('nan')):.2f}",
                   verdict=(v.get("verdict") or {}).get("sentence"))
        if two:
            ctx.update(sec_mean=f"{v['mean_second']:.3g}", sec_err=f"{v['second_rel_error_pct']:.2f}")
    if a.get("models"):
        ctx["fig"] = surrogate_png(a["models"], pts, ad.factors, a["targets"], v, ad.second, out / "adaptive.png",
                                   tols=a["tolerances"], chain_target=chain_target, reference=a.get("reference"))
    return ctx
