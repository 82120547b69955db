"""Slow, obviously-correct references written from the papers' equations, and the
headless-browser check of the reports."""

from __future__ import annotations

import re
import shutil
import subprocess

import numpy as np


def play_ref(r: float, u, y0: float = 0.0) -> np.ndarray:
    """Shan & Leang eq. (9), one sample at a time."""
    y, out = y0, []
    for x in u:
        y = max(x - r, min(x + r, y))
        out.append(y)
    return np.array(out)


def pi_ref(thresholds, weights, k, g0, g1, u, offset=0.0) -> np.ndarray:
    """Shan & Leang eq. (10) as a plain sum of plays driven by f = g0 u + g1."""
    f = g0 * np.asarray(u, dtype=float) + g1
    v = offset + k * f
    for r, w in zip(thresholds, weights, strict=True):
        v = v + w * play_ref(r, f)
    return v


def span(x) -> float:
    return float(np.max(x) - np.min(x))


def chromium() -> str | None:
    """The headless Chromium (or Chrome) on this machine, or None."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if shutil.which(name):
            return shutil.which(name)
    return None


CHROMIUM_MISSING = (
    "headless Chromium is not installed (.ci/system-deps installs Debian's chromium where it can)"
)


def rendered_figures(html_path) -> tuple[int, int, str]:
    """Render a report in headless Chromium: ``(figures loaded, figures, DOM)``, from
    the report's own load check (``data-figures="ok/total"``)."""
    proc = subprocess.run(
        [
            chromium(),
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--allow-file-access-from-files",
            "--virtual-time-budget=10000",
            "--dump-dom",
            html_path.as_uri(),
        ],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    loaded = re.search(r'data-figures="(\d+)/(\d+)"', proc.stdout)
    assert loaded, "the report's load check did not run"
    return int(loaded.group(1)), int(loaded.group(2)), proc.stdout


def run_true(stage, controller, r, seed):
    """``controller.step(r_k, y_k + noise_k, r_{k + delay})`` against the true
    simulated stage (a :class:`~hystcomp.stages.ModalStage`), from rest:
    its Bouc-Wen H stepped, then its creep and modes as one state space
    (python-control's realisation of ``stage.linear``); the measured error."""
    ss = stage.linear.to_statespace()
    A, b, c = np.asarray(ss.A, float), np.asarray(ss.B, float)[:, 0], np.asarray(ss.C, float)[0]
    x = np.zeros(A.shape[0])
    h = stage.H.stepper()
    noise = np.random.default_rng(seed).normal(0.0, stage.noise_rms, r.size)
    controller.reset()
    e = np.empty(r.size)
    for k in range(r.size):
        meas = float(c @ x) + noise[k]
        e[k] = r[k] - meas
        ahead = r[min(k + controller.delay, r.size - 1)]
        x = A @ x + b * h.step(controller.step(r[k], meas, ahead))
    return e
