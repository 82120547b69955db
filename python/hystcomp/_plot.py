"""Figures for the results' ``plot`` methods; matplotlib is imported only when
one is drawn."""

from __future__ import annotations

import io
from pathlib import Path


def figure_axes(fig, figsize: tuple[float, float], rows: int, cols: int):
    """``fig`` (a new figure of ``figsize`` when None) and a ``rows x cols`` grid of
    axes in it, for the ``plot`` methods of the results."""
    import matplotlib.pyplot as plt  # deferred: matplotlib is optional

    if fig is None:
        fig = plt.figure(figsize=figsize)
    return fig, fig.subplots(rows, cols)


def save_figure(fig, path, *, force: bool = False, dpi: int = 120) -> None:
    """Render ``fig`` in memory (the format from ``path``'s suffix, PNG without
    one) and write it to ``path`` atomically (:func:`hystcomp.io.atomic_write`:
    a write-protected file only with ``force``)."""
    from .io import atomic_write  # deferred: io imports the core

    buf = io.BytesIO()
    fig.savefig(buf, format=Path(path).suffix.lstrip(".") or "png", dpi=dpi)
    atomic_write(path, buf.getvalue(), force=force)
