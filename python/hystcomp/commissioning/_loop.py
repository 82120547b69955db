"""The closed loop of a deployed controller around a cascade ``H`` then ``G``,
sample by sample: ``y_k`` is measured, the controller gives ``u_k``, the plant
advances. Used for the predictions of :func:`~hystcomp.design` (on the
identified model) and by :meth:`Design.simulate`."""

from __future__ import annotations

import numpy as np

from .._metrics import percent_errors
from ..models import DiscreteTF


class _TFStepper:
    """A strictly proper ``B(z^-1)/A(z^-1)`` in transposed direct form: the output
    of sample k needs only earlier inputs (:meth:`output`), then :meth:`update`
    takes the input of sample k."""

    __slots__ = ("a", "b", "z")

    def __init__(self, G: DiscreteTF):
        num, den = np.asarray(G.num, float), np.asarray(G.den, float)
        n = max(num.size, den.size)
        b = np.zeros(n)
        a = np.zeros(n)
        b[: num.size] = num / den[0]
        a[: den.size] = den / den[0]
        self.b = [float(v) for v in b]
        self.a = [float(v) for v in a]
        self.z = [0.0] * (n - 1)

    def output(self) -> float:
        return self.z[0] if self.z else 0.0

    def update(self, x: float) -> None:
        z, a, b = self.z, self.a, self.b
        y = b[0] * x + (z[0] if z else 0.0)
        m = len(z)
        for i in range(m - 1):
            z[i] = b[i + 1] * x + z[i + 1] - a[i + 1] * y
        if m:
            z[m - 1] = b[m] * x - a[m] * y


def run_loop(controller, H, G: DiscreteTF, reference, *, offset=0.0, noise=None, preview=False):
    """Run ``controller`` (``step(r, y[, r_ahead])``, from rest) against
    ``y = G[H[u]] + offset`` (+ ``noise`` on the measurement).

    Returns ``(y, u, e)``: the noise-free output, the command and the measured
    error ``r - (y + noise)``.
    """
    r = np.asarray(reference, float)
    n = r.size
    w = np.zeros(n) if noise is None else np.asarray(noise, float)
    controller.reset()
    h = H.stepper()
    g = _TFStepper(G)
    delay = int(getattr(controller, "delay", 0))
    y = np.empty(n)
    u = np.empty(n)
    step = controller.step
    rl, wl = r.tolist(), w.tolist()
    for k in range(n):
        yk = g.output() + offset
        y[k] = yk
        if preview:
            uk = step(rl[k], yk + wl[k], rl[min(k + delay, n - 1)])
        else:
            uk = step(rl[k], yk + wl[k])
        u[k] = uk
        g.update(h.step(uk))
    return y, u, r - (y + w)


def last_period_errors(e: np.ndarray, r: np.ndarray, period: int) -> tuple[float, float]:
    """``(e_max, e_rms)`` over the last whole period, percent of the reference's range."""
    stop = (e.size // period) * period
    return percent_errors(e[stop - period : stop], float(np.ptp(r)))
