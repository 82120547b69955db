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


def rendered(fig, path, dpi: int = 120) -> bytes:
    """``fig`` rendered in memory in the format of ``path``'s suffix (PNG without
    one): the bytes a caller writes with :func:`hystcomp.io.atomic_write`."""
    buf = io.BytesIO()
    fig.savefig(buf, format=Path(path).suffix.lstrip(".") or "png", dpi=dpi)
    return buf.getvalue()
