"""The package's entry points, as tables that the tests of a class of inputs run
over (tests/project/test_entry_points.py), so that a rule is checked at every
entry point and a new feature joins the checks by adding a row here.

- :func:`signal_entry_points`: every call that takes a signal (an array of
  samples): ``simulate`` of every model kind of the corpus (so every kind the
  package saves, forward and inverse, whole and through a stepper), the
  controller's block run, the fits and the recording builder.
- :data:`COUNT_ENTRY_POINTS`: every call that takes a count (an integer
  setting): threads, delays, periods, orders, numbers of plays and levels.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np

import hystcomp as hc
from hystcomp import identify

CORPUS = Path(__file__).parent / "corpus" / "model_files"
DT = 1e-4


def corpus_models() -> dict[str, object]:
    """Every valid model file of the corpus, loaded (file name -> model)."""
    out = {}
    for path in sorted(CORPUS.glob("valid_*.json")):
        out[path.name] = hc.load(path)
    return out


def _run(controller, r, y):
    """A controller's block run from rest (it keeps its state between runs)."""
    controller.reset()
    return controller.run(r, y)


def _signal(n: int = 64) -> np.ndarray:
    """A small input inside every corpus model's range (+-0.5)."""
    return 0.5 * np.sin(np.linspace(0.0, 4.0 * np.pi, n))


def signal_entry_points() -> list[tuple[str, Callable[[object], object]]]:
    """``(id, call)``: ``call(u)`` passes the signal ``u`` to one entry point."""
    rows: list[tuple[str, Callable[[object], object]]] = []
    for name, model in corpus_models().items():
        if isinstance(model, hc.Controller):  # reference and measurement; its closed loop
            rows.append((f"{name}:run(r)", lambda r, m=model: _run(m, r, np.zeros(64))))
            rows.append((f"{name}:run(y)", lambda y, m=model: _run(m, np.zeros(64), y)))
            rows.append(
                (f"{name}:simulate(plant, r)", lambda r, m=model: m.simulate(_plant(m.dt), r))
            )
            continue
        if callable(getattr(model, "simulate", None)):
            rows.append((f"{name}:simulate", model.simulate))
        if callable(getattr(model, "stepper", None)):
            rows.append((f"{name}:stepper.simulate", lambda u, m=model: m.stepper().simulate(u)))
    x = _signal()
    rows += [
        ("identify.fit_pi(u)", lambda u: identify.fit_pi(u, x, 4)),
        ("identify.fit_pi(y)", lambda y: identify.fit_pi(x, y, 4)),
        ("identify.fit_dynamics(u)", lambda u: identify.fit_dynamics(u, x, DT, order=1)),
        ("identify.fit_rate_pi(u)", lambda u: identify.fit_rate_pi(u, x, DT, 4)),
        ("identify.fit_rate_pi(y)", lambda y: identify.fit_rate_pi(x, y, DT, 4)),
        ("io.Recording(u)", lambda u: hc.io.Recording(u, x, DT)),
        ("IterativeControl.run(v_d)", lambda v: hc.IterativeControl(0.5).run(lambda u: u, v, 2)),
        ("simulate_loop(reference)", lambda r: hc.simulate_loop(_plant(), r, _pid())),
    ]
    return rows


def _plant(dt=DT):
    return hc.DiscreteTF([0.0, 0.5], [1.0, -0.5], dt)


def _pid():
    return hc.PID(0.1, 0.01, 0.0, DT)


def _controller(delay):
    return hc.Controller(_pid(), dt=DT, delay=delay)


COUNT_ENTRY_POINTS: list[tuple[str, Callable[[object], object]]] = [
    ("models.set_threads(n)", hc.models.set_threads),
    ("Controller(delay=)", _controller),
    ("RepetitiveControl(period=)", lambda n: hc.RepetitiveControl(n, 0.1, (0.5, -0.5))),
    ("RepetitiveControl(m1=)", lambda n: hc.RepetitiveControl(100, 0.1, (0.5, -0.5), m1=n)),
    (
        "PrandtlIshlinskii.exponential(n=)",
        lambda n: hc.PrandtlIshlinskii.exponential(n, 0.1, 0.02, 6.0),
    ),
    ("identify.fit_pi(n=)", lambda n: identify.fit_pi(_signal(), _signal(), n)),
    ("identify.fit_rate_pi(n=)", lambda n: identify.fit_rate_pi(_signal(), _signal(), DT, n)),
    (
        "identify.fit_dynamics(order=)",
        lambda n: identify.fit_dynamics(_signal(), _signal(), DT, order=n),
    ),
    (
        "identify.fit_preisach(levels=)",
        lambda n: identify.fit_preisach(_signal(), _signal(), levels=n),
    ),
    ("stages.flexure(delay=)", lambda n: hc.stages.flexure(delay=n)),
    ("stages.decaying_sinusoid(cycles=)", lambda n: hc.stages.decaying_sinusoid(1.0, cycles=n)),
]


def roundtrip_json(model) -> dict:
    """The model's file content as a dict (for comparing two loads)."""
    return json.loads(json.dumps(model.to_dict()))
