"""Archived run records for ``ricecal paper-compare``: results kept in a ``runs.csv``.

The paper comparison is about 30 core-hours of full-scale runs. Their run directories
(dumps of 20 000 spheres each) are not committed; the per-run records that
``paper-compare`` writes (``docs/paper-comparison/runs.csv``) are. This module lets a later
``paper-compare`` use those records for the state points its run store has no result for,
so that the document can be regenerated, and a campaign extended, without rerunning what
was already run.

A record is matched to a state point by what the campaign file states, not by the state-point
hash: ``design`` (the campaign's ``name``), ``variant`` (rolling model, lever, clump, time
step, fill mass and rig, :func:`ricecal.paper.compare.variant_of`), ``seed`` and the nine
factors. The hash also fingerprints the rendered input files, and those changed in their last
digits with the CPU until 2026-12-17 (the clump volume went through BLAS, whose kernel the CPU
picks; ``grain._dot3`` since), so the hash cannot find every older record. The hash the
record ran under is kept as ``archived_hash``; ``result_source`` says where each row's result
came from (:data:`FROM_STORE`, or :data:`ARCHIVE_PREFIX` and the file name). The run store
always wins: an archived record only fills a ``not run`` row.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pandas as pd

from ricecal.errors import InputError
from ricecal.model.factors import Factors

log = logging.getLogger(__name__)

#: Columns that identify a state point in an archive (besides the nine factors).
KEY_COLUMNS = ("design", "variant", "seed")
#: ``result_source`` of a row whose result is in the run store.
FROM_STORE = "store"
#: ``result_source`` of a row filled from an archive: this, then the archive's file name.
ARCHIVE_PREFIX = "archive "
#: Columns that say where a row's result came from, not what it is.
ORIGIN_COLUMNS = ("statepoint_hash", "archived_hash", "result_source")
_TOL = 1e-9


def factor_columns() -> tuple[str, ...]:
    """The nine factor columns of a runs table (Table 3 order)."""
    return tuple(Factors().to_dict())


def load_archive(path: str | Path) -> pd.DataFrame:
    """Read an archived ``runs.csv`` and keep its rows that have a result.

    Parameters
    ----------
    path : str or Path
        A ``runs.csv`` written by ``ricecal paper-compare``.

    Returns
    -------
    DataFrame
        The rows whose ``status`` is not ``not run``, with ``archived_hash`` set to the hash
        each ran under (its own ``archived_hash`` if it was itself filled from an archive).

    Raises
    ------
    InputError
        If the file is missing, unreadable, lacks a key, factor or ``status`` column, or holds
        two results for one state point.
    """
    from ricecal.paper.settings import NOT_RUN

    path = Path(path)
    if not path.is_file():
        raise InputError(f"--archive {path}: no such file; give a runs.csv written by ricecal paper-compare "
                         f"(e.g. docs/paper-comparison/runs.csv)")
    try:
        df = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as err:
        raise InputError(f"--archive {path}: not a readable CSV ({err}); give a runs.csv written by "
                         f"ricecal paper-compare") from err
    need = [*KEY_COLUMNS, *factor_columns(), "status", "statepoint_hash"]
    missing = [c for c in need if c not in df.columns]
    if missing:
        raise InputError(f"--archive {path}: column(s) {', '.join(missing)} missing; a runs.csv written by "
                         f"ricecal paper-compare has them")
    df = df[df["status"].astype(str) != NOT_RUN].copy()
    own = df["archived_hash"] if "archived_hash" in df else pd.Series(np.nan, index=df.index)
    df["archived_hash"] = own.where(own.notna() & (own.astype(str) != ""), df["statepoint_hash"])
    dup = df.duplicated([*KEY_COLUMNS, *factor_columns()], keep=False)
    if dup.any():
        first = df[dup].iloc[0]
        raise InputError(f"--archive {path}: {int(dup.sum())} rows give results for the same state point "
                         f"(e.g. design {first['design']}, seed {first['seed']}, hashes "
                         f"{', '.join(df.loc[dup, 'archived_hash'].astype(str).head(2))}); keep one row each")
    df["result_source"] = ARCHIVE_PREFIX + path.name
    return df.reset_index(drop=True)


def archived(result_source: pd.Series) -> pd.Series:
    """Which rows' results came from an archive (by their ``result_source``)."""
    return result_source.astype(str).str.startswith(ARCHIVE_PREFIX)


def _matches(archive: pd.DataFrame, row: dict) -> pd.DataFrame:
    sel = np.ones(len(archive), dtype=bool)
    for k in KEY_COLUMNS:
        sel &= (archive[k].astype(str) == str(row[k])).to_numpy()
    for k in factor_columns():
        sel &= np.isclose(pd.to_numeric(archive[k], errors="coerce").to_numpy(dtype=float), float(row[k]),
                          rtol=0.0, atol=_TOL)
    return archive[sel]


def fill_from_archive(runs: pd.DataFrame, archive: pd.DataFrame) -> pd.DataFrame:
    """Fill the ``not run`` rows of a runs table from archived records of the same state points.

    Parameters
    ----------
    runs : DataFrame
        Rows of :func:`ricecal.paper.compare.collect` (its ``statepoint_hash`` is the hash a
        run would have here).
    archive : DataFrame
        :func:`load_archive` output.

    Returns
    -------
    DataFrame
        ``runs`` with each matched ``not run`` row replaced by the archived result (every
        column but ``statepoint_hash`` and the key and factor columns), with its
        ``archived_hash`` and ``result_source``; the other rows as they were.
    """
    from ricecal.paper.settings import NOT_RUN

    keep = {*KEY_COLUMNS, *factor_columns(), "statepoint_hash"}
    rows = runs.to_dict("records")
    n_not, n = sum(r["status"] == NOT_RUN for r in rows), 0
    for r in rows:
        if r["status"] != NOT_RUN:
            continue
        hit = _matches(archive, r)
        if hit.empty:
            continue
        r.update({k: v for k, v in hit.iloc[0].to_dict().items() if k not in keep})
        n += 1
    log.info("archive: %d of %d not-run rows filled from archived records", n, n_not)
    cols = list(dict.fromkeys([*runs.columns, *archive.columns, *ORIGIN_COLUMNS]))
    return pd.DataFrame(rows, columns=cols)
