"""Figures for the results' ``plot`` methods; matplotlib is imported only when
one is drawn."""

from __future__ import annotations


def figure_axes(fig, figsize: tuple[float, float], rows: int, cols: int):
    """``fig`` (a new figure of ``figsize`` when None) and a ``rows x cols`` grid of
    axes in it, for the ``plot`` methods of the results."""
    import matplotlib.pyplot as plt  # deferred: matplotlib is optional

    if fig is None:
        fig = plt.figure(figsize=figsize)
    return fig, fig.subplots(rows, cols)
