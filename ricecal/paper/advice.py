"""The advice under the README's "Calibrated parameters" table: one short block per rice.

Each block says what to put in a deck (the include file and the values), what the one AOR test
fixes and what it leaves loose, how sure the verification is, and the one command that reruns a
verification run; the caveat every rice shares is said once, after the blocks. Numbers are rounded
as a person writes them (3 significant digits, one decimal of a percent); the exact values are in
the material files and the records.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Mapping

from ricecal.model.factors import FACTOR_BY_KEY, FACTOR_BY_SYMBOL
from ricecal.paper.settings import VERIFICATION_POINT

#: The factors the paper calibrated (X5, X6): every block states them, calibrated or held.
PAPER_CALIBRATED = ("friction_rr", "rolling_rr")
#: The paper's 3 % criterion on the verification error, %.
CRITERION_PCT = 3.0
#: ricecal's calibrated value and the paper's EDEM one "coincide" within this share of the EDEM value.
SAME_AS_EDEM = 0.05
#: A calibration interval wider than this share of its solution's value is "loose".
LOOSE_WIDTH = 0.5
#: Where the README links a rice's records (the folder name is the rice's campaign file's stem).
RECORDS_LINK = "docs/calibration"


def edem_point(rice: str) -> dict[str, float]:
    """The paper's calibrated EDEM values of ``rice``: {friction_rr, rolling_rr} (its verification point)."""
    return dict(zip(PAPER_CALIBRATED, VERIFICATION_POINT[rice]))


def coincides_with_edem(rice: str, point: Mapping[str, float], interval: Mapping) -> bool:
    """True where every factor the paper calibrated lies within :data:`SAME_AS_EDEM` of its EDEM
    value, or (the solved factor) the EDEM value lies inside its calibration interval: as far as the
    campaign's runs tell, the paper's EDEM point is then a LIGGGHTS calibration too."""
    def near(k: str, v: float) -> bool:
        if k not in point:
            return False
        if abs(point[k] - v) <= SAME_AS_EDEM * abs(v):
            return True
        return interval.get("factor") == k and interval.get("low") is not None and \
            interval["low"] <= v <= interval["high"]

    return all(near(k, v) for k, v in edem_point(rice).items())


def is_loose(interval: Mapping | None) -> bool:
    """True where the CCD's runs do not pin the solved factor: an open end, or wider than
    :data:`LOOSE_WIDTH` of its value."""
    if not interval or interval.get("low") is None:
        return False
    width, value = interval["high"] - interval["low"], abs(interval["value"])
    return bool(interval.get("low_open") or interval.get("high_open") or value == 0 or width > LOOSE_WIDTH * value)


def _g(v: float) -> str:
    return f"{v:.3g}"


def _use(rice: str, folder: str, point: Mapping[str, float], moved: list[str], interval: Mapping) -> str:
    keys = list(dict.fromkeys([*moved, *PAPER_CALIBRATED]))
    values = ", ".join(f"{k} {_g(point[k])}" + ("" if k in moved else " (held)") for k in keys if k in point)
    edem = edem_point(rice)
    beside = (f"next to the paper's EDEM values ({', '.join(_g(v) for v in edem.values())})"
              if coincides_with_edem(rice, point, interval) else "not the paper's EDEM values, which give other "
              "angles in LIGGGHTS")
    return (f"**Use** the include file in [{folder}/material/]({folder}/material/): {values}, the other factors at "
            f"the Table 3 means, cdt rolling friction; {beside}.")


def _fixes(target: Mapping) -> str:
    iv = target.get("interval") or {}
    solved = FACTOR_BY_SYMBOL.get(str(target.get("solved_for")), FACTOR_BY_KEY.get(str(target.get("solved_for"))))
    solved_key = solved.key if solved else iv.get("factor")
    chosen = [k for k in target.get("natural", {}) if k != solved_key]
    rule = re.sub(r"\s*\(coded distance\)|\w+=", "", str(target.get("rule") or "")).strip()
    how = f"{' and '.join(chosen)} chosen ({rule}), {solved_key} solved" if chosen else f"{solved_key} solved"
    if not iv or iv.get("low") is None:
        pinned = ""
    elif is_loose(iv):
        pinned = f": loose, {_g(iv['low'])} to {_g(iv['high'])} all give the angle (95 %)"
    else:
        pinned = f": pinned to {_g(iv['low'])}–{_g(iv['high'])} (95 %)"
    return f"**Fixed by the AOR**: {how}{pinned}."


def _sure(ver: Mapping, pending: bool) -> str:
    iv, n = ver.get("interval") or {}, (ver.get("interval") or {}).get("n")
    err = (ver.get("verdict") or {}).get("error_pct", ver["rel_error_of_mean_pct"])   # signed where known
    which = "multi-view " if ver.get("response") == "aor_multiview_deg" else ""
    mean = f"{which}verification mean {ver['mean_aor_deg']:.1f}° ({err:+.1f} %, {n} seeds)"
    if abs(err) > CRITERION_PCT:
        return f"**How sure**: {mean}: misses the 3 % criterion" + ("; a refinement is under way." if pending else ".")
    span = f"95 % interval {iv['ci_low']:.1f}–{iv['ci_high']:.1f}°" if "ci_low" in iv else ""
    inside = (ver.get("verdict") or {}).get("resolved") is not False
    return f"**How sure**: {mean}, {span}, " + ("inside ±3 %." if inside else _beyond(iv, ver["mean_aor_deg"], err) +
                                                   ("; a refinement is under way." if pending else "."))


def edges_past(iv: Mapping, target_deg: float) -> list[str]:
    """``["0.07° past −3 %"]``: by how much an interval of the mean (``ci_low``, ``ci_high``, deg)
    reaches beyond each edge of the ±3 % criterion around ``target_deg``; empty inside it."""
    lo, hi = target_deg * (1 - CRITERION_PCT / 100), target_deg * (1 + CRITERION_PCT / 100)
    return ([f"{lo - iv['ci_low']:.2f}° past −3 %"] if iv.get("ci_low") is not None and iv["ci_low"] < lo else []) + \
           ([f"{iv['ci_high'] - hi:.2f}° past +3 %"] if iv.get("ci_high") is not None and iv["ci_high"] > hi else [])


def _beyond(iv: Mapping, mean: float, err_pct: float) -> str:
    """``0.07° past −3 %``: where an interval of the mean crosses one edge of the criterion (``wider
    than ±3 %`` where it crosses both)."""
    past = edges_past(iv, mean / (1 + err_pct / 100))
    return past[0] if len(past) == 1 else "wider than ±3 %"


def rice_block(rice: str, folder: Path, ver: Mapping, target: Mapping, pending: bool = False) -> str:
    """The advice of one verified rice: use, fixed by the AOR, how sure, check it.

    Parameters
    ----------
    rice : str
        ``HWR`` or ``DWR``.
    folder : Path
        Its records folder (``docs/calibration/<rice>``): the link and the command name it.
    ver : mapping
        The verification a user takes (``verification.json``, or the refinement's last round).
    target : mapping
        ``target.json``: the factors the target moved, the rule, the solved factor's interval.
    pending : bool
        A refinement of the verification (missed, or its interval unsettled) is under way.
    """
    link = f"{RECORDS_LINK}/{folder.name}"
    point = ver.get("point") or {}
    moved = list(target.get("natural", {})) or list(PAPER_CALIBRATED)
    lines = [f"**{rice}**", "",
             f"- {_use(rice, link, point, moved, target.get('interval') or {})}",
             f"- {_fixes(target)}",
             f"- {_sure(ver, pending)}",
             f"- **Check it**: `ricecal run {link}/material/{rice}-verify.yaml` reruns one verification run."]
    return "\n".join(lines)


def shared_caveat(targets: Mapping[str, Mapping]) -> str:
    """The caveat said once for every rice whose solved factor the AOR test leaves loose, or ''."""
    if not any(is_loose(t.get("interval")) for t in targets.values()):
        return ""
    return ("One angle fixes one combination of factors: ricecal chooses one and solves the other. Where a machine "
            "simulation is sensitive to a loose one, try it across its range or add a second measurement: the "
            "pile's height sees both frictions, a balance friction_rr alone "
            "([measured](docs/calibration/second-measurement.md)).")


def word_count(markdown: str) -> int:
    """Words of prose in ``markdown``: table rows, code spans and link targets left out."""
    text = "\n".join(ln for ln in markdown.splitlines() if not ln.lstrip().startswith("|"))
    text = re.sub(r"`[^`]*`", " ", text)
    text = re.sub(r"\]\([^)]*\)", "]", text)
    return len(re.findall(r"[A-Za-z0-9][\w.\-–°%±']*", text))
