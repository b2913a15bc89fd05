"""Matplotlib for the generated figures (the paper's, the datasets benchmark's): the Agg
backend, imported only when a figure is drawn (``plots`` extra), and one way to save."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from gear_rig_sim.errors import ConfigError


def pyplot() -> Any:
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    try:
        import matplotlib
    except ImportError:
        raise ConfigError("figures", "need matplotlib: pip install 'gear_rig_sim[plots]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig: Any, out: Path, name: str, dpi: int = 90) -> None:
    """Lay out, write ``out/name`` and close the figure."""
    fig.tight_layout()
    fig.savefig(out / name, dpi=dpi)
    pyplot().close(fig)


__all__ = ["pyplot", "save"]
