"""What every figure of the studies shares: the matplotlib set-up (no display) and saving.

``FORMATS`` are the files each figure is written as; tests may narrow it.
"""
from __future__ import annotations

from pathlib import Path

FORMATS = ("png", "pdf")


def pyplot():
    """matplotlib.pyplot with the Agg back end and the house style."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.rcParams.update({"font.size": 9, "axes.titlesize": 9, "axes.labelsize": 9,
                         "legend.fontsize": 7, "xtick.labelsize": 8, "ytick.labelsize": 8,
                         "axes.grid": True, "grid.alpha": 0.3, "savefig.dpi": 150})
    return plt


def save(fig, out: Path, name: str, *, tight: bool = True) -> list[Path]:
    """``out/name.png`` and ``.pdf``; ``tight=False`` for a figure in constrained layout
    that must keep its own box (no second draw for a tight one)."""
    from gelswell.results.outdir import write_atomic
    paths = []
    try:
        for ext in FORMATS:
            p = out / f"{name}.{ext}"
            # whole or not at all: a full disk leaves no half-written figure
            write_atomic(p, lambda fh, ext=ext: fig.savefig(
                fh, format=ext, bbox_inches="tight" if tight else None), mode="wb")
            paths.append(p)
    finally:
        import matplotlib.pyplot as plt
        plt.close(fig)
    return paths
