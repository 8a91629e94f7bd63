"""Shared fixtures: paths, and a marker for tests that need the real LIGGGHTS."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent
CAMPAIGNS = ROOT / "campaigns"
DATA = Path(__file__).resolve().parent / "data"

needs_liggghts = pytest.mark.skipif(shutil.which("liggghts") is None,
                                    reason="LIGGGHTS not installed (make setup installs it)")


def write_design(tmp_path: Path, base: str = "test-small.yaml", **overrides) -> Path:
    """Copy a campaign design into tmp_path with its output there, applying top-level overrides."""
    data = yaml.safe_load((CAMPAIGNS / base).read_text())
    data["output"] = str(tmp_path / "out")
    for key, value in overrides.items():
        if value is None:
            data.pop(key, None)
        else:
            data[key] = value
    path = tmp_path / "design.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path
