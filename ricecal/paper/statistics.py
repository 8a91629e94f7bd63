"""A ricecal campaign's screening and CCD statistics beside the paper's Tables 5 and 9.

The paper's numbers are packaged (``ricecal/data/paper_table5.csv``, ``paper_table9.csv``, as
printed; "<0.0001" is kept as 0.0001). A campaign of one of the paper's rices writes
``screening_effects.csv`` and ``ccd_anova.csv`` (:mod:`ricecal.calibrate.chain`); :func:`beside_paper`
puts them side by side and :func:`write_beside` writes them as Markdown next to the campaign's
report (``ricecal report``). The CCD sums of squares compare in kind, not in number, when the two
CCDs span other ranges (the paper's came from its own steepest-ascent path).
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path

import pandas as pd

from ricecal.errors import InputError
from ricecal.fileio import atomic_write
from ricecal.model.factors import FACTOR_BY_SYMBOL
from ricecal.paper.settings import VARIETIES

BESIDE_NAME = "beside-paper.md"


def packaged(name: str) -> pd.DataFrame:
    """A packaged table of the paper (``ricecal/data/<name>``; ``#`` lines are comments)."""
    with resources.files("ricecal").joinpath("data", name).open("r", encoding="utf-8") as fh:
        return pd.read_csv(fh, comment="#")


def _read(path: Path, what: str) -> pd.DataFrame:
    if not path.is_file():
        raise InputError(f"{path}: no {what}; the campaign has not finished that stage (ricecal report shows "
                         "what it has)")
    return pd.read_csv(path)


def _variety(variety: str) -> str:
    if variety not in VARIETIES:
        raise InputError(f"variety must be one of {', '.join(VARIETIES)} (the paper's rices), got {variety!r}")
    return variety


def table5_beside(effects: pd.DataFrame, variety: str) -> pd.DataFrame:
    """PB effects, sums of squares and p of a campaign (``screening_effects.csv``) beside Table 5.

    Returns one row per factor: symbol, parameter, then ``effect``, ``ss`` and ``p`` each as
    ``ricecal`` and ``paper`` columns (deg, deg^2, -).
    """
    v = _variety(variety)
    paper = packaged("paper_table5.csv").set_index("factor").reindex(effects["factor"])  # NaN: not in Table 5
    return pd.DataFrame({"factor": effects["factor"].to_numpy(),
                         "parameter": [FACTOR_BY_SYMBOL[x].description for x in effects["factor"]],
                         "effect ricecal": effects["effect"].to_numpy(),
                         "effect paper": paper[f"{v}_effect"].to_numpy(),
                         "SS ricecal": effects["ss"].to_numpy(), "SS paper": paper[f"{v}_ss"].to_numpy(),
                         "p ricecal": effects["p"].to_numpy(), "p paper": paper[f"{v}_p"].to_numpy()})


def table9_beside(anova: pd.DataFrame, variety: str) -> pd.DataFrame:
    """CCD Type III ANOVA of a campaign (``ccd_anova.csv``) beside Table 9 (df, SS and p of each)."""
    v = _variety(variety)
    paper = packaged("paper_table9.csv").set_index("source").reindex(anova["source"])  # NaN: not in Table 9
    return pd.DataFrame({"source": anova["source"].to_numpy(), "df ricecal": anova["df"].to_numpy(),
                         "df paper": paper["df"].to_numpy(), "SS ricecal": anova["ss"].to_numpy(),
                         "SS paper": paper[f"{v}_ss"].to_numpy(), "p ricecal": anova["p"].to_numpy(),
                         "p paper": paper[f"{v}_p"].to_numpy()})


def _fmt(x, p_value: bool = False) -> str:
    if isinstance(x, str):
        return x
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return ""
    if p_value and x <= 1e-4:
        return "<0.0001"  # as Minitab prints it
    if isinstance(x, float) and abs(x) < 1e-9:
        return "0"
    return f"{x:.4g}" if isinstance(x, float) else str(x)


def markdown(df: pd.DataFrame) -> str:
    """A plain Markdown table of ``df`` (numbers to 4 significant digits; p values as Minitab prints them)."""
    head = "| " + " | ".join(df.columns) + " |"
    rule = "|" + "|".join("---" for _ in df.columns) + "|"
    pcol = [c.startswith("p ") for c in df.columns]
    body = ["| " + " | ".join(_fmt(v, p) for v, p in zip(row, pcol)) + " |" for row in df.itertuples(index=False)]
    return "\n".join([head, rule, *body])


def beside_paper(campaign_dir: str | Path, variety: str) -> dict[str, pd.DataFrame]:
    """The tables a campaign folder has so far beside the paper's: ``table5`` and/or ``table9``."""
    d = Path(campaign_dir)
    out = {}
    if (d / "screening_effects.csv").is_file():
        out["table5"] = table5_beside(_read(d / "screening_effects.csv", "PB effects"), variety)
    if (d / "ccd_anova.csv").is_file():
        out["table9"] = table9_beside(_read(d / "ccd_anova.csv", "CCD ANOVA"), variety)
    return out


def write_beside(campaign_dir: str | Path, variety: str) -> Path | None:
    """Write ``beside-paper.md`` into the campaign folder; None when it has neither stage yet."""
    tables = beside_paper(campaign_dir, variety)
    if not tables:
        return None
    parts = [f"# {variety}: ricecal's statistics beside the paper's", ""]
    if "table5" in tables:
        parts += ["## Plackett-Burman screening (the paper's Table 5)", "",
                  "Effect: mean AOR at +1 minus at -1, deg; SS: sum of squares, deg^2.", "",
                  markdown(tables["table5"]), ""]
    if "table9" in tables:
        parts += ["## Central composite design, Type III ANOVA (the paper's Table 9)", "",
                  "The two CCDs span their own steepest-ascent ranges, so the sums of squares compare in kind.",
                  "", markdown(tables["table9"]), ""]
    path = Path(campaign_dir) / BESIDE_NAME
    atomic_write(path, "\n".join(parts))
    return path
