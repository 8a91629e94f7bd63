"""Matplotlib for the report figures: the headless Agg backend and one way to save a figure."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

#: Resolution of every saved figure, dots per inch.
DPI = 110


def save_png(fig, path: str | Path) -> Path:
    """Lay out, save as PNG at :data:`DPI` and close ``fig``; returns ``path``."""
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return Path(path)


__all__ = ["plt", "save_png", "DPI"]
