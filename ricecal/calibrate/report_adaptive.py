"""The adaptive-calibration part of the campaign report: tables, the surrogate map and the
side-by-side comparison with the paper's chain (used by :func:`ricecal.calibrate.report.write_report`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import numpy as np
import pandas as pd

from ricecal.calibrate.spec import SECOND_RESPONSES
from ricecal.figures import plt, save_png

SECTION = """
{% if ad %}<h2>6. Adaptive calibration (<code>strategy: {{ ad.strategy }}</code>)</h2>
<p>Searched box: {{ ad.box }}. Targets: AOR <b>{{ target }}&deg;</b> &plusmn; {{ ad.tol0 }}, and
<b>{{ ad.second }} = {{ ad.t1 }} {{ ad.unit }}</b> &plusmn; {{ ad.tol1 }} (<code>campaign.adaptive.second_response</code>):
two responses fix the two-factor answer where one AOR leaves a curve. Budget {{ ad.budget }} simulations,
verification included; used <b>{{ ad.sims }}</b>. Surrogates: Gaussian processes (Matérn 5/2, per-factor length
scales, white noise for the seed scatter); the next point minimises the surrogate misfit, or explores when that
point was already simulated (rules: <code>ricecal.calibrate.adaptive</code>).</p>
{{ ad.points }}{{ ad.history }}
{% for n in ad.notes %}<p class="note">{{ n }}</p>{% endfor %}
{% if ad.ver %}{{ ad.ver }}<p class="{{ 'ok' if ad.success else 'note' }}"><b>Adaptive verification:</b>
AOR {{ ad.aors }}&deg; (mean {{ ad.mean_aor }}&deg;, error of the mean {{ ad.err }} %, max replicate {{ ad.max_err }} %);
{{ ad.second }} {{ ad.sec_mean }} {{ ad.unit }} (error {{ ad.sec_err }} %).
{{ 'Within both tolerances.' if ad.success else 'NOT within both tolerances.' }}</p>{% endif %}
{% if ad.fig %}<img src="{{ ad.fig }}" alt="adaptive surrogate map">{% endif %}{% endif %}
{% if cmp %}<h2>Chain against adaptive, same campaign</h2>{{ cmp }}
<p>Simulations count every run, jam retries and verification included. The chain's answer lies on its AOR
iso-curve, chosen by <code>campaign.choose</code>; its second-response error shows whether that choice agrees with
the second measurement.</p>{% endif %}
"""


def surrogate_png(models, points: pd.DataFrame, factors, targets, ver: dict | None, second: str,
                  path: Path) -> str | None:
    """Surrogate mean of both responses over a 2-factor box, target iso-lines, simulated points."""
    if len(factors) != 2:
        return None
    g = np.linspace(-1, 1, 81)
    xx, yy = np.meshgrid(g, g)
    grid = np.column_stack([xx.ravel(), yy.ravel()])
    f0, f1 = factors
    nat = lambda f, c: f.low + (np.asarray(c) + 1) / 2 * (f.high - f.low)  # noqa: E731
    fig, ax = plt.subplots(figsize=(6.4, 5.0))
    z0 = models[0].predict(grid)[0].reshape(xx.shape)
    z1 = models[1].predict(grid)[0].reshape(xx.shape)
    cs = ax.contourf(nat(f0, xx), nat(f1, yy), z0, 14, cmap="viridis")
    fig.colorbar(cs, ax=ax, label="surrogate AOR / deg")
    ax.contour(nat(f0, xx), nat(f1, yy), z0, [targets[0]], colors="w", linewidths=2)
    ax.contour(nat(f0, xx), nat(f1, yy), z1, [targets[1]], colors="tab:orange", linewidths=2, linestyles="--")
    ax.plot([], [], "w-", lw=2, label=f"AOR = {targets[0]:g} deg")
    ax.plot([], [], "--", color="tab:orange", lw=2, label=f"{second} = {targets[1]:g} {SECOND_RESPONSES[second]}")
    search = points[points["stage"] == "adaptive"]
    for r in search.itertuples():
        ax.plot(getattr(r, f0.key), getattr(r, f1.key), "o", color="k" if r.kind == "start" else "tab:red", ms=5)
        ax.annotate(str(r.run), (getattr(r, f0.key), getattr(r, f1.key)), fontsize=7, color="w",
                    xytext=(3, 3), textcoords="offset points")
    if ver:
        ax.plot(ver["point"][f0.key], ver["point"][f1.key], "*", color="tab:orange", ms=16, mec="k",
                label="verified point")
    ax.set_xlabel(f0.key)
    ax.set_ylabel(f1.key)
    ax.legend(loc="upper right", fontsize=7, framealpha=0.8)
    ax.set_title("adaptive search: start (black), proposals (red)")
    return save_png(fig, path).name


def adaptive_context(stage: dict, spec, out: Path, html: Callable[[pd.DataFrame, str], Any]) -> dict:
    """Template context of the adaptive section."""
    a, ad = stage, spec.adaptive
    pts = a["table"]
    unit = SECOND_RESPONSES[ad.second]
    cols = ["run", "stage", "iteration", "kind", *[f.key for f in ad.factors], "aor_deg", ad.second, "n_ok",
            "status"]
    hist = pd.DataFrame([{"iteration": h["iteration"], "data": h["n_data"], "sims before": h["sims_so_far"],
                          "best point": ", ".join(f"{k} {v:.4g}" for k, v in h["best_natural"].items()),
                          "AOR model / deg": f"{h['best_pred'][0]:.2f} ± {h['best_sd'][0]:.2f}",
                          f"{ad.second} model": f"{h['best_pred'][1]:.3g} ± {h['best_sd'][1]:.2g}",
                          "misfit J": h["best_misfit"], "decision": h["decision"]} for h in a["history"]])
    ctx = {"strategy": spec.strategy, "box": ", ".join(f"{k} {lo:g}..{hi:g}" for k, (lo, hi) in a["box"].items()),
           "second": ad.second, "unit": unit, "t1": f"{ad.second_target:g}",
           "tol0": f"{a['tolerances'][0]:.3g} deg ({ad.tol_pct:g} %)",
           "tol1": f"{a['tolerances'][1]:.3g} {unit} ({ad.second_tol_pct:g} %)", "budget": ad.budget,
           "sims": a["simulations"], "notes": a["notes"],
           "points": html(pts[[c for c in cols if c in pts]], "Adaptive design points (one row per point; "
                          "response = mean over its ok runs)"),
           "history": html(hist, "Surrogate refits: best point, its model values (mean ± latent sd) and the decision")}
    v = a.get("verification")
    if v and v.get("n_ok"):
        vt = pd.DataFrame({"seed": v["seeds"][:len(v["aor_deg"])], "AOR / deg": v["aor_deg"],
                           f"{ad.second} / {unit}": v["second"], "Relative error / %": v["rel_error_pct"]})
        ctx.update(ver=html(vt, "Adaptive verification runs (verification seeds)"), success=v["success"],
                   aors=", ".join(f"{x:.2f}" for x in v["aor_deg"]), mean_aor=f"{v['mean_aor_deg']:.2f}",
                   err=f"{v['rel_error_of_mean_pct']:.2f}", max_err=f"{v['max_rel_error_pct']:.2f}",
                   sec_mean=f"{v['mean_second']:.3g}", sec_err=f"{v['second_rel_error_pct']:.2f}")
    if a.get("models"):
        ctx["fig"] = surrogate_png(a["models"], pts, ad.factors, a["targets"], v, ad.second, out / "adaptive.png")
    return ctx
