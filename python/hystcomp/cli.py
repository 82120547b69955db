"""The ``hystcomp`` command line: thin commands over the library's functions.

Every command has ``--help``; bad arguments or unreadable files exit with code 2
and a one-line message on stderr. ``--json`` prints machine-readable output.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import math
import os
import re
import sys

import numpy as np

from . import __version__
from ._errors import HystcompError
from ._metrics import percent_errors
from ._plot import rendered
from ._signals import triangle
from .control import (
    PID,
    Cascade,
    Controller,
    DiscreteTF,
    RepetitiveControl,
    rc_stability,
    simulate_loop,
)
from .identify import METHODS, MIMO_MODELS
from .io import atomic_write, check_target, load, load_recording, save
from .learning import IterativeControl
from .models import MimoModel
from .stages import HystereticStage, iterative_stage, repetitive_stage, shan_leang_hysteresis
from .studies import desired_trajectories

_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")
"""A negative number as an argument, exponent forms included (argparse's own
pattern takes ``-1e-3`` for an option)."""


def _finite_float(text: str) -> float:
    """A number option's value: a finite float (``nan`` and ``inf`` are not
    settings)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return v


def _fraction(text: str) -> float:
    """A fraction option's value: a number in [0, 1)."""
    v = _finite_float(text)
    if not 0.0 <= v < 1.0:
        raise argparse.ArgumentTypeError(f"expected a fraction in [0, 1), got {text!r}")
    return v


class _Parser(argparse.ArgumentParser):
    """The parser of every command and subcommand: one-line errors, negative
    numbers in any form taken as values, and every ``type=float`` option finite."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NUMBER
        self.register("type", float, _finite_float)

    def error(self, message: str):  # one line, exit code 2, naming the option first
        if message.startswith("argument "):  # "argument --dt: ..." -> "--dt: ..."
            message = message[len("argument ") :]
        self.exit(2, f"{self.prog}: error: {message}\n")


MAX_SAMPLES = 50_000_000
"""Longest signal a command generates (400 MB per float64 array)."""


class CliError(Exception):
    """A bad argument found after parsing (exit code 2, one line)."""


def _read_signal(path: str, column) -> np.ndarray:
    """One column of a CSV / text / .mat / .npz file (see hystcomp.load_recording)."""
    col = int(column) if isinstance(column, str) and column.isdigit() else column
    return load_recording(path, u=col, y=col).u


def _write_csv(path: str | None, header: list[str], cols: list[np.ndarray], force=False) -> None:
    lines = [",".join(header)]
    lines += [",".join(repr(float(v)) for v in row) for row in zip(*cols, strict=True)]
    text = "\n".join(lines) + "\n"
    if path in (None, "-"):
        sys.stdout.write(text)
    else:
        atomic_write(path, text, force=force)


def _emit(args, data: dict, text: str) -> None:
    if getattr(args, "json", False):
        print(json.dumps(data, indent=1, default=float))
    else:
        print(text)


def _emit_designs(args, rows: list, lines: list) -> int:
    """Print the designs of ``hystcomp design``, one per frequency: with
    ``--json`` the one design's row, or ``{"designs": rows}`` for several;
    else ``lines``. Returns the exit status 0."""
    _emit(args, rows[0] if len(rows) == 1 else {"designs": rows}, "\n".join(lines))
    return 0


def _load_model(path: str, method: str | None = None, cannot: str = ""):
    """The model in ``path``; with ``method``, one that has it (else the CLI error
    says the model ``cannot`` do that)."""
    model = load(path)
    if method is not None and not hasattr(model, method):
        raise CliError(f"MODEL: {path} holds a {model.kind}, which {cannot}")
    return model


def _cmd_demo(args) -> int:
    from ._demo import run_demo  # deferred: the demo fits models (scipy.optimize)

    for name in ("report.md", "report.html"):  # refuse a protected report before the work
        check_target(os.path.join(args.out, name), args.force)
    path, _ = run_demo(args.out, quick=args.quick, quiet=args.json, force=args.force)
    _emit(
        args,
        {"report": str(path), "markdown": str(path.with_suffix(".md"))},
        f"report written to {path} (and {path.with_suffix('.md')})",
    )
    return 0


MAX_AMPLITUDE = 1e6
"""Largest drive amplitude the example and the RC command take, in volts (a
stage's amplifier gives tens to hundreds of volts)."""


def _check_amplitude(a: float) -> None:
    if not (np.isfinite(a) and 0 < a <= MAX_AMPLITUDE):
        raise CliError(f"--amplitude: expected an amplitude in (0, {MAX_AMPLITUDE:g}] V, got {a:g}")


def _cmd_example(args) -> int:
    H = shan_leang_hysteresis()
    a = args.amplitude
    _check_amplitude(a)
    ramp = np.linspace(0.0, a, 501)
    cycle = np.concatenate([ramp, ramp[::-1][1:], -ramp[1:], -ramp[::-1][1:]])
    u = np.concatenate([cycle, cycle])  # two cycles of a triangle from 0
    v = H.simulate(u)
    back = H.inverse().simulate(v)
    n = cycle.size
    up, down = v[n : n + 501], v[n + 500 : n + 1001][::-1]  # 2nd cycle: rise to +a, fall to 0
    span = v.max() - v.min()
    width = 100 * np.abs(down - up).max() / span
    err = float(np.abs(back - u).max())
    _emit(
        args,
        {"range": float(span), "loop_width_percent": float(width), "inverse_error": err},
        f"hystcomp {__version__}: Shan & Leang P-I model, n = {H.n} plays, triangle +-{a:g} V\n"
        f"  output {v.min():+.4f} .. {v.max():+.4f} (range {span:.4f})\n"
        f"  loop width at equal input: {width:.2f} % of range\n"
        f"  exact inverse: max |H^-1[H[u]] - u| = {err:.2e} V",
    )
    return 0


def _cmd_simulate(args) -> int:
    model = _rezeroed(_load_model(args.model, "simulate", "cannot simulate"), args)
    u = _read_signal(args.input, args.column)
    y = model.simulate(u)
    if args.json:
        _emit(args, {"kind": model.kind, "u": u.tolist(), "y": y.tolist()}, "")
    else:
        _write_csv(args.output, ["u", "y"], [u, y], args.force)
    return 0


def _cmd_compensate(args) -> int:
    loaded = _load_model(args.model, "inverse", "has no inverse")
    model = _rezeroed(loaded, args)
    r = _read_signal(args.reference, args.column)
    inv = model.inverse()
    saved = (loaded.meta or {}).get("delay", 0)
    delay = saved if args.delay is None else args.delay
    if delay < 0:
        raise CliError(f"--delay: expected an integer >= 0, got {delay}")
    # The delay as preview: the command leads the reference by `delay` samples
    # (the last sample held at the end), as Controller.run does for its
    # feedforward; the stage's output then arrives on time.
    ahead = r[np.minimum(np.arange(r.size) + delay, r.size - 1)]
    u = inv.simulate(ahead)
    out = model.simulate(u)
    # What the stage shows: its output `delay` samples after each command (the
    # first samples hold the first output).
    pred = out[np.maximum(np.arange(r.size) - delay, 0)]
    e = (pred - r)[min(delay, r.size - 1) :]
    span = float(np.ptp(r)) or 1.0
    e_max, e_rms = percent_errors(e, span)
    if args.output:
        _write_csv(args.output, ["reference", "u", "predicted"], [r, u, pred], args.force)
    data = {
        "kind": model.kind,
        "inverse": type(inv).__name__,
        "delay": int(delay),
        "e_max": e_max,
        "e_rms": e_rms,
        "u_min": float(u.min()),
        "u_max": float(u.max()),
    }
    if args.json and not args.output:
        data["u"] = u.tolist()
    text = (
        f"feedforward input for {r.size} samples, leading the reference by {delay} "
        f"samples (the delay): u in [{u.min():.6g}, {u.max():.6g}]\n"
        f"predicted error: e_max {e_max:.3g} %, e_rms {e_rms:.3g} % of the reference range"
    )
    if not args.output and not args.json:
        _write_csv(None, ["reference", "u", "predicted"], [r, u, pred])
        print(text, file=sys.stderr)
        return 0
    _emit(args, data, text)
    return 0


def _cmd_ilc(args) -> int:
    if args.model:
        model = _load_model(args.model)
        stage = (
            model
            if isinstance(model, HystereticStage)
            else HystereticStage(model, dt=args.dt, noise_rms=args.noise)
        )
    else:
        stage = iterative_stage()
    if args.trajectory in ("ramp", "sine"):
        if not 2 <= args.samples <= MAX_SAMPLES:
            raise CliError(f"--samples: expected 2 to {MAX_SAMPLES}, got {args.samples}")
        v_d = desired_trajectories(n=args.samples)[args.trajectory]
    else:
        v_d = _read_signal(args.trajectory, args.column)
    rho = args.rho if args.rho is not None else stage.rho_max
    if rho is None:
        raise CliError("--rho: the model gives no mu_max; give the learning gain")
    res = IterativeControl(rho).run(
        stage, v_d, args.iterations, tol=args.tol, progress=False if args.json else None
    )
    if args.output:
        _write_csv(args.output, ["v_d", "u", "v"], [v_d, res.u, res.v], args.force)
    data = {
        "rho": rho,
        "iterations": int(res.iterations),
        "trials": int(len(res.e_max)),
        "e_max": list(map(float, res.e_max)),
        "e_rms": list(map(float, res.e_rms)),
    }
    text = "\n".join(
        [f"iterative control, rho = {rho:.4g}, {len(res.e_max)} trials"]
        + [
            f"  trial {k:3d}: e_max {a:7.3f} %  e_rms {b:7.3f} %"
            for k, (a, b) in enumerate(zip(res.e_max, res.e_rms, strict=True))
            if k < 3 or k == len(res.e_max) - 1 or k % 10 == 0
        ]
    )
    _emit(args, data, text)
    return 0


def _plant_from_args(args):
    if args.plant:
        G = _load_model(args.plant)
        if hasattr(G, "plant"):  # a stage file: its cascade H + G
            return G.plant
        if not isinstance(G, DiscreteTF | Cascade):
            raise CliError(
                f"--plant: expected a DiscreteTF, Cascade or stage model file, got {G.kind}"
            )
        return G
    if (args.num is None) != (args.den is None):
        raise CliError("--num/--den: give both the numerator and the denominator of G")
    if args.num is None:
        return repetitive_stage().plant
    return DiscreteTF(args.num, args.den, args.dt)


def _cmd_rc(args) -> int:
    plant = _plant_from_args(args)
    dt = plant.dt
    f = args.frequency
    if not (np.isfinite(f) and 0 < f < 0.25 / dt):
        raise CliError(
            f"--frequency: expected a scan frequency in (0, {0.25 / dt:g}) Hz "
            f"(a period of at least 4 samples), got {f:g}"
        )
    period = int(round(1.0 / (f * dt)))
    if period > MAX_SAMPLES:
        raise CliError(
            f"--frequency: {f:g} Hz is a period of {period} samples at dt = {dt:g} s; "
            f"expected at least {1.0 / (MAX_SAMPLES * dt):.3g} Hz ({MAX_SAMPLES} samples at most)"
        )
    _check_amplitude(args.amplitude)
    if not 1 <= args.periods or args.periods * period > MAX_SAMPLES:
        raise CliError(
            f"--periods: expected 1 to {MAX_SAMPLES // period} periods "
            f"({MAX_SAMPLES} samples at most), got {args.periods}"
        )
    pid = PID(args.kp, args.ki, args.kd, dt)
    rc = RepetitiveControl.with_cutoff(period, args.k_rc, args.cutoff, dt, m1=args.m1, m2=args.m2)
    st = rc_stability(plant, pid, rc)
    r = triangle(args.frequency, args.amplitude, dt, args.periods)
    res = simulate_loop(plant, r, pid, rc=rc)
    data = {
        "k_rc": args.k_rc,
        "k_rc_max": st.k_rc_max,
        "k_rc_max_theorem1": st.k_rc_max_theorem1,
        "phase_ok": bool(st.phase_ok),
        "binding_frequency": st.binding_frequency,
        "stable_without_rc": bool(st.stable_without_rc),
        "ok": bool(st.ok),
        "e_max": res.e_max,
        "e_rms": res.e_rms,
        "convergence_time": res.convergence_time,
    }
    text = (
        f"{st}\n"
        f"simulation: {args.periods} periods of a {args.frequency:g} Hz triangle: "
        f"e_max {res.e_max:.3f} %, e_rms {res.e_rms:.3f} %, "
        + (
            "did not converge"
            if res.convergence_time is None
            else f"converged after {res.convergence_time:.3f} s"
        )
    )
    _emit(args, data, text)
    return 0 if st.ok else 1


def _fit_meta(args, method: str, samples: int, errors: dict, **fields) -> dict:
    """The meta block of a model ``hystcomp fit`` writes: the units (``--units``;
    "none" when not given), the provenance (the recordings, the time, ``method``,
    the software, the ``samples`` and the finite ``errors``) and ``fields``."""
    prov = {
        "source": ", ".join(os.path.basename(str(p)) for p in args.recording),
        "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "method": method,
        "software": f"hystcomp {__version__}",
        "samples": samples,
    }
    prov.update({k: float(v) for k, v in errors.items() if v is not None and np.isfinite(v)})
    units_in, units_out = args.units if args.units else ("none", "none")
    return dict(fields, input_units=units_in, output_units=units_out, provenance=prov)


def _with_provenance(fit, rec, args, best=None):
    """The fitted model as deployed (with the fit's output gain and offset,
    :attr:`~hystcomp.identify.Fit.deployable`) carrying its meta block: the
    delay it was fitted with, the sample time, and what it came from and how
    well it fits (with ``best``, :func:`~hystcomp.identify.fit_best`'s table)."""
    method = f"hystcomp fit --model {args.model}" + (
        f" (best: {fit.method})" if args.model == "auto" else ""
    )
    keys = ("e_max", "e_rms", "val_e_max", "val_e_rms", "noise_floor")
    meta = _fit_meta(args, method, len(rec), {k: getattr(fit, k) for k in keys})
    prov = meta["provenance"]
    if best is not None:
        prov["validation"] = best.scheme
        prov["candidates"] = [
            {
                k: r[k]
                for k in ("method", "val_e_rms", "cv_se", "params", "status")
                if r[k] is not None and not (isinstance(r[k], float) and not np.isfinite(r[k]))
            }
            for r in best.rows
        ]
    return fit.deployable.with_meta(delay=int(fit.delay), dt=rec.dt, **meta)


def _mimo_with_provenance(fit, recs, args):
    """A multi-axis fit's model as deployed (about its operating point,
    :attr:`~hystcomp.identify.MimoFit.deployable`) carrying its meta block as a
    single-axis fit's does (no ``delay``: the kinds carry their per-input
    delays), the errors averaged over the outputs."""
    method = f"hystcomp fit --model {args.model or 'linear'} (fit_mimo, order {fit.order})"
    errors = {"e_rms": float(np.mean(fit.e_rms))}
    meta = _fit_meta(args, method, sum(len(r) for r in recs), errors, dt=fit.model.dt)
    meta["provenance"]["validation"] = fit.validation
    return fit.deployable.with_meta(**meta)


def _fit_recordings(args):
    """``(recordings, fit, best)`` of ``hystcomp fit``: the method's fit, or
    :func:`~hystcomp.identify.fit_best`'s (``best``) for ``--model auto``."""
    from . import identify  # deferred: identify imports scipy.optimize (slow)

    u_col, y_col = args.columns if args.columns else (None, None)
    kind = args.model
    if len(args.recording) > 1 and kind != "auto":
        raise CliError(f"recording: --model {kind} fits one recording; several need --model auto")
    recs = [identify.load_recording(p, u=u_col, y=y_col, dt=args.dt) for p in args.recording]
    rec = recs[0]
    if kind == "auto":
        if args.validation == 0:
            raise CliError("--validation: --model auto compares the families on held-out data")
        best = identify.fit_best(
            recs if len(recs) > 1 else rec.u,
            None if len(recs) > 1 else rec.y,
            rec.dt,
            folds=args.folds,
            validation=args.validation,
            n=args.n,
            levels=args.levels,
            progress=False if (args.json or args.no_progress) else None,
        )
        return recs, best.fit, best
    if METHODS[kind].needs_dt and rec.dt is None:
        raise CliError("--dt: the recording has no time column; give the sample time")
    val = 0.25 if args.validation is None else (args.validation or None)
    fit = identify.fit(
        kind, rec.u, rec.y, rec.dt, validation=val, n=args.n, levels=args.levels, order=args.order
    )
    return recs, fit, None


def _save_figure_of(draw, path, force) -> None:
    """Draw a figure (``draw()``) off screen and save it to ``path``."""
    import matplotlib  # deferred: matplotlib is optional

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt  # deferred: after choosing the backend

    fig = draw()
    try:
        atomic_write(path, rendered(fig, path), force=force)
    finally:
        plt.close(fig)


def _save_fit_plot(fit, rec, path, force) -> None:
    _save_figure_of(lambda: fit.plot(dt=rec.dt), path, force)


def _cmd_fit_mimo(args) -> int:
    """``hystcomp fit --inputs ... --outputs ...``: a stage with several inputs and
    outputs (:func:`~hystcomp.identify.fit_mimo`), one recording an experiment;
    ``--out`` writes the fitted model about its operating point."""
    from . import identify  # deferred: identify imports scipy.optimize (slow)

    kind = args.model or "linear"
    if kind not in MIMO_MODELS:
        raise CliError(
            f"--model: {kind} fits one input and one output; with --inputs and --outputs "
            f"expected {', '.join(MIMO_MODELS)}"
        )
    recs = _mimo_recordings(args)
    fit = identify.fit_mimo(recs, args.dt, order=args.order, model=kind)
    if args.out:
        save(_mimo_with_provenance(fit, recs, args), args.out, force=args.force)
    data = {
        "model": kind,
        "order": fit.order,
        "orders": fit.orders,
        "validation": fit.validation,
        "inputs": list(args.input_columns),
        "outputs": list(args.output_columns),
        "nrmse": fit.nrmse.tolist(),
        "e_rms": fit.e_rms.tolist(),
        "noise_nrmse": fit.noise_nrmse.tolist(),
        "experiment_nrmse": fit.experiment_nrmse.tolist(),
        "time_s": fit.info["time_s"],
        "saved": str(args.out) if args.out else None,
    }
    data["coupling"] = [
        {"frequency_hz": c["frequency_hz"], "largest": c["largest"], "ratio": c["ratio"].tolist()}
        for c in fit.coupling()
    ]
    if args.plot:
        _save_figure_of(lambda: fit.plot(), args.plot, args.force)
    _emit(args, data, f"{', '.join(args.recording)}:\n{fit.summary()}")
    return 0


def _cmd_fit(args) -> int:
    if args.input_columns or args.output_columns:
        return _cmd_fit_mimo(args)
    if args.model in MIMO_MODELS:
        raise CliError(
            f"--model: {args.model} is a model of several inputs and outputs; give "
            "--inputs and --outputs (lists of columns)"
        )
    args.model = args.model or "pi"
    args.order = 2 if args.order is None else args.order
    recs, fit, best = _fit_recordings(args)
    rec = recs[0]
    kind = args.model
    if args.out:
        save(_with_provenance(fit, rec, args, best), args.out, force=args.force)
    if args.plot:
        _save_fit_plot(fit, rec, args.plot, args.force)
    data = {
        "model": kind,
        "kind": fit.model.kind,
        "e_max": fit.e_max,
        "e_rms": fit.e_rms,
        "val_e_max": fit.val_e_max,
        "val_e_rms": fit.val_e_rms,
        "delay": fit.delay,
        "warmup": fit.warmup,
        "noise_floor": fit.noise_floor,
        "at_floor": fit.at_floor,
        "converged": bool(fit.success),
        "params": fit.model.to_dict(),
        "saved": str(args.out) if args.out else None,
        "plot": str(args.plot) if args.plot else None,
    }

    def pct(v):
        return "     -" if v is None else f"{v:6.3f}"

    lines = []
    if best is not None:
        data["model"] = best.method
        data["candidates"] = best.rows
        data["validation"] = best.scheme
        data["reason"] = best.reason
        lines += [
            f"hysteresis families on {', '.join(args.recording)} (* the best):",
            best.table(),
            "",
        ]
        kind = best.method
    lines += [
        f"{kind} fit of {', '.join(args.recording)} ({sum(len(r) for r in recs)} samples, "
        f"delay {fit.delay}, warm-up {fit.warmup})",
        "            e_max %   e_rms %",
        f"  fit        {pct(fit.e_max)}    {pct(fit.e_rms)}",
        f"  validation {pct(fit.val_e_max)}    {pct(fit.val_e_rms)}",
        f"  {fit.floor_report()}",
    ]
    if not fit.success:
        lines.append(f"  NOT CONVERGED: {fit.message}")
    if args.out:
        lines.append(f"model saved to {args.out}")
    if args.plot:
        lines.append(f"plot saved to {args.plot}")
    _emit(args, data, "\n".join(lines))
    return 0


def _plant_path(controller_path: str) -> str:
    """Where ``hystcomp design -o c.json`` writes the plant: ``c.plant.json``."""
    root, ext = os.path.splitext(controller_path)
    return f"{root}.plant{ext or '.json'}"


def _check_loop(args, controller) -> int:
    """``hystcomp check`` of a controller file: each closed-loop recording
    (columns r, u, y) against its plant model's prediction."""
    from .commissioning import check_controller  # deferred: loads identify (scipy)

    plant = _load_model(args.plant or _plant_path(args.model), "simulate", "cannot simulate")
    data, lines = {"controller": args.model, "recordings": []}, []
    for path in args.recording:
        cols = [load_recording(path, u=c, y="y", dt=args.dt) for c in ("r", "u")]
        c = check_controller(controller, plant, cols[0].u, cols[1].u, cols[0].y)
        data["recordings"].append({"recording": path, **dataclasses.asdict(c)})
        lines += [f"{args.model} on {path} ({c.samples} samples, closed loop):", c.table()]
    _emit(args, data, "\n".join(lines))
    return 0


def _cmd_check(args) -> int:
    from . import identify  # deferred: identify loads scipy

    model = load(args.model)
    if isinstance(model, Controller):
        return _check_loop(args, model)
    if isinstance(model, MimoModel) or args.input_columns or args.output_columns:
        return _check_mimo(args, model)
    u_col, y_col = args.columns if args.columns else (None, None)
    data, lines = {"model": args.model, "recordings": []}, []
    for path in args.recording:
        rec = identify.load_recording(path, u=u_col, y=y_col, dt=args.dt)
        c = identify.check_model(model, rec.u, rec.y, delay=args.delay, rezero_samples=args.rezero)
        data["recordings"].append({"recording": path, **dataclasses.asdict(c)})
        lines += [f"{args.model} on {path} ({c.samples} samples after the warm-up):", c.table()]
    _emit(args, data, "\n".join(lines))
    return 0


def _check_mimo(args, model) -> int:
    """``hystcomp check MODEL REC... --inputs ... --outputs ...``: a multi-axis
    model on experiments it was not fitted on
    (:func:`~hystcomp.identify.check_mimo`), pooled over the recordings."""
    from . import identify  # deferred: identify loads scipy

    if not isinstance(model, MimoModel):
        raise CliError(
            f"--inputs: {args.model} is a model of one input and one output; give --columns"
        )
    c = identify.check_mimo(model, _mimo_recordings(args))
    data = {
        "model": args.model,
        "recordings": list(args.recording),
        "nrmse": c.nrmse.tolist(),
        "e_rms": c.e_rms.tolist(),
        "experiment_nrmse": c.experiment_nrmse.tolist(),
        "offset_nrmse": c.offset_nrmse.tolist(),
        "offset": c.offset.tolist(),
    }
    _emit(args, data, f"{args.model} on {', '.join(args.recording)}:\n{c.table()}")
    return 0


def _check_arguments(c) -> None:
    """The arguments of ``hystcomp check``."""
    c.add_argument(
        "model",
        help="a model file (hystcomp fit -o; of several axes: with --inputs and --outputs), or "
        "a controller file (hystcomp design -o) checked with its plant on closed-loop "
        "recordings (columns r, u, y)",
    )
    c.add_argument("recording", nargs="+", help="recordings it was not fitted on")
    c.add_argument(
        "--plant", help="a controller's plant model (default: MODEL's .plant.json beside it)"
    )
    _recording_columns(c)
    _axes_columns(c)
    c.add_argument("--dt", type=float, help="sample time (s)")
    c.add_argument(
        "--delay", type=int, help="samples between command and output (default: the file's)"
    )
    c.add_argument(
        "--rezero",
        type=int,
        metavar="SAMPLES",
        help="samples at the start the offset is re-zeroed over (default: the warm-up)",
    )


def _cmd_excite_mimo(args) -> int:
    """``hystcomp excite --inputs m``: orthogonal multisine experiments, one CSV
    (t, u1..um) an experiment, ``OUT-1.csv``, ``OUT-2.csv``, ..."""
    from .commissioning import mimo_multisine  # deferred: only this command needs it

    if args.output in (None, "-"):
        raise CliError("--output: --inputs writes one CSV an experiment; give a file name")
    ex = mimo_multisine(
        args.dt,
        args.u_min,
        args.u_max,
        args.inputs,
        realisations=args.realisations,
        periods=args.periods,
        period=args.period,
        bandwidth=0.94 if args.bandwidth is None else args.bandwidth,
        amplitude=args.amplitude,
        slew=args.slew,
        seed=args.seed,
    )
    root, ext = os.path.splitext(args.output)
    paths = [f"{root}-{k + 1}{ext or '.csv'}" for k in range(len(ex.experiments))]
    header = ["t", *(f"u{j + 1}" for j in range(args.inputs))]
    for path, u in zip(paths, ex.experiments, strict=True):
        t = np.arange(u.shape[0]) * ex.dt
        _write_csv(path, header, [t, *u.T], args.force)
    n = ex.experiments[0].shape[0]
    _emit(
        args,
        {"experiments": paths, "samples": n, "dt": ex.dt, "period": ex.period},
        f"{len(paths)} experiments of {n} samples ({args.periods} periods of {ex.period}) at "
        f"dt = {ex.dt:g} s, lines to {ex.f[-1]:g} Hz: {paths[0]} ... {paths[-1]}",
    )
    return 0


def _cmd_excite(args) -> int:
    from .commissioning import excitation  # deferred: only this command needs it

    if args.inputs is not None:
        return _cmd_excite_mimo(args)
    ex = excitation(
        args.dt,
        args.u_min,
        args.u_max,
        args.seed,
        bandwidth=0.5 if args.bandwidth is None else args.bandwidth,
        creep=args.creep,
        layout=args.layout,
        u_rest=args.u_rest,
        amplitude=args.amplitude,
        slew=args.slew,
    )
    _write_csv(args.output, ["t", "u"], [ex.t, ex.u], args.force)
    seg_path = None
    if args.output not in (None, "-"):
        seg_path = _segments_path(args.output)
        seg = {"dt": ex.dt, "samples": len(ex), "segments": ex.segments, "seed": ex.seed}
        atomic_write(seg_path, json.dumps(seg, indent=1) + "\n", force=args.force)
    parts = ", ".join(
        f"{name} {a * ex.dt:g}-{b * ex.dt:g} s" for name, (a, b) in ex.segments.items()
    )
    text = f"excitation: {len(ex)} samples at dt = {ex.dt:g} s ({parts})"
    if args.output in (None, "-"):
        print(text, file=sys.stderr)
        return 0
    _emit(
        args,
        {
            "samples": len(ex),
            "dt": ex.dt,
            "segments": ex.segments,
            "output": args.output,
            "segments_file": seg_path,
        },
        f"{text}; written to {args.output}, its segments to {seg_path}",
    )
    return 0


def _segments_path(output: str) -> str:
    """``OUT.segments.json`` beside the excitation ``OUT.csv`` (its suffix replaced)."""
    root, _ = os.path.splitext(output)
    return root + ".segments.json"


def _read_segments(path: str) -> dict:
    """The segments of ``hystcomp excite``'s ``OUT.segments.json``."""
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
    except (OSError, ValueError) as exc:
        raise CliError(f"--segments: cannot read {path}: {exc}") from None
    seg = data.get("segments") if isinstance(data, dict) else None
    if not isinstance(seg, dict):
        raise CliError(f"--segments: {path} holds no 'segments' object (hystcomp excite writes it)")
    return seg


def _design_targets(args) -> list[tuple[float, str | None, str | None]]:
    """``(frequency, controller file, report folder)`` of each asked frequency:
    ``-o c.json`` and ``--report R`` as given for one, ``c-25Hz.json`` and
    ``R/25Hz`` for each of several."""
    freqs = args.frequency
    if len(set(freqs)) != len(freqs):
        raise CliError(f"--frequency: expected different frequencies, got {freqs}")
    out = []
    for f in freqs:
        tag = f"{f:g}Hz"
        path, rep = args.output, args.report
        if len(freqs) > 1:
            if path:
                root, ext = os.path.splitext(path)
                path = f"{root}-{tag}{ext or '.json'}"
            if rep:
                rep = os.path.join(rep, tag)
        out.append((f, path, rep))
    return out


def _design_row(d, path, report) -> dict:
    """The ``--json`` summary of one design."""
    return {
        "frequency": d.settings["frequency"],
        "rc_frequency": d.settings["rc_frequency"],
        "controller": d.name,
        "hysteresis": d.H_method,
        "delay": d.delay,
        "pid": d.pid.params(),
        "margins": d.margins,
        "frf_margins": d.frf_margins,
        "noise_rms": d.noise_rms,
        "rc": d.rc.params(),
        "filters": [f.params() for f in d.filters],
        "damping_loop": [f.params() for f in d.damping_loop],
        "damping": [{k: v for k, v in r.items() if k != "controller"} for r in d.damping],
        "table": d.table,
        "saved": path,
        "report": report,
    }


def _cmd_design_mimo(args) -> int:
    """``hystcomp design A B ... --inputs ... --outputs ...``: the multi-axis
    design (:func:`~hystcomp.commissioning.design_mimo`), one recording an
    experiment, for each ``--frequency``."""
    from .commissioning import design_mimo  # deferred: design fits models (scipy.optimize)

    for name, given in (
        ("--feedforward", args.feedforward),
        ("--robust", args.robust),
        ("--damping", args.damping),
        ("--robustness", args.robustness),
        ("--no-compensator", args.no_compensator),
        ("--segments", args.segments is not None),
        ("--report", args.report is not None),
    ):
        if given:
            raise CliError(f"{name}: not available for a stage with several axes")
    recs = _mimo_recordings(args)
    targets = _design_targets(args)
    for _, path, _ in targets:  # refuse a protected file before the work
        if path:
            check_target(path, args.force)
    dt = args.dt if args.dt is not None else recs[0].dt
    if dt is None:
        raise CliError("--dt: the recordings have no time column; give the sample time")
    rows, lines, d = [], [], None
    for f, path, _ in targets:  # one identification (the first design's) for every frequency
        d = design_mimo(
            recs,
            f,
            dt=dt,
            fit=None if d is None else d.fit,
            check=None if d is None else d.check,
            rc=not args.no_rc,
            decouple=not args.per_axis,
            gain_margin=args.gain_margin,
            phase_margin=args.phase_margin,
        )
        if path:
            save(d.controller, path, force=args.force)
        rows.append(
            {
                "frequency": f,
                "margins": d.margins,
                "pids": [p.params() for p in d.pids],
                "decoupler": d.decoupler.tolist(),
                "table": d.table,
                "saved": path,
            }
        )
        lines.append(f"{f:g} Hz:\n{d.summary()}")
        if path:
            lines.append(f"controller saved to {path}")
    return _emit_designs(args, rows, lines)


def _cmd_design(args) -> int:
    from .commissioning import design  # deferred: design fits models (scipy.optimize)

    if args.input_columns or args.output_columns:
        return _cmd_design_mimo(args)
    if len(args.recording) != 1:
        raise CliError(
            f"recording: a single-axis design takes one recording, got {len(args.recording)} "
            "(several are the experiments of a stage with several axes: --inputs, --outputs)"
        )
    u_col, y_col = args.columns if args.columns else (None, None)
    rec = load_recording(args.recording[0], u=u_col, y=y_col, dt=args.dt)
    if rec.dt is None:
        raise CliError("--dt: the recording has no time column; give the sample time")
    targets = _design_targets(args)
    for _, path, rep in targets:  # refuse a protected file before the work
        for name in ("report.md", "report.html") if rep else ():
            check_target(os.path.join(rep, name), args.force)
        for target in (path, _plant_path(path)) if path else ():
            check_target(target, args.force)
    d = design(
        rec.u,
        rec.y,
        rec.dt,
        targets[0][0],
        rc=not args.no_rc,
        compensator=not args.no_compensator,
        feedforward=args.feedforward,
        gain_margin=args.gain_margin,
        phase_margin=args.phase_margin,
        k_rc_fraction=args.k_rc_fraction,
        robust=args.robust,
        damping=args.damping,
        segments=None if args.segments is None else _read_segments(args.segments),
        units=None
        if args.units is None
        else {"input_units": args.units[0], "output_units": args.units[1]},
    )
    rows, lines = [], []
    for i, (f, path, rep) in enumerate(targets):
        di = d if i == 0 else d.retarget(f)  # one identification for every frequency
        if path:
            save(di.controller, path, force=args.force)
            save(di.plant, _plant_path(path), force=args.force)
        report = None
        if rep:
            import matplotlib  # deferred: matplotlib is optional

            matplotlib.use("Agg", force=True)
            report = str(di.report(rep, force=args.force))
        rows.append(_design_row(di, path, report))
        lines.append(di.summary())
        if args.robustness:
            from .commissioning import robustness_table  # deferred: with the option

            rows[-1]["robustness"] = di.robustness()
            lines += ["with the modes of G moved:", robustness_table(rows[-1]["robustness"])]
        if path:
            lines.append(f"controller saved to {path} (its plant to {_plant_path(path)})")
        if report:
            lines.append(f"report written to {report}")
    return _emit_designs(args, rows, lines)


def _cmd_sweep(args) -> int:
    from .sweep import command  # deferred: pandas and dask load only for a sweep

    return command(args)


def _int_or_name(s: str):
    return int(s) if s.lstrip("-").isdigit() else s


def _recording_columns(c) -> None:
    """The ``--columns U Y`` argument of a command that reads a recording."""
    c.add_argument(
        "--columns",
        nargs=2,
        type=_int_or_name,
        metavar=("U", "Y"),
        help="input and output columns (0-based or header names) or variables",
    )


def _axes_columns(c) -> None:
    """The ``--inputs``/``--outputs`` arguments of a command that reads the
    recordings of a stage with several axes."""
    c.add_argument(
        "--inputs",
        nargs="+",
        type=_int_or_name,
        dest="input_columns",
        help="input columns of a stage with several axes (with --outputs; one recording an "
        "experiment)",
    )
    c.add_argument(
        "--outputs", nargs="+", type=_int_or_name, dest="output_columns", help="its output columns"
    )


def _mimo_recordings(args) -> list:
    """The recordings of ``--inputs``/``--outputs``, refused with ``--columns``."""
    if args.columns:
        raise CliError("--columns: give --columns U Y for one axis or --inputs/--outputs, not both")
    if not (args.input_columns and args.output_columns):
        raise CliError(
            "--inputs: a stage with several axes needs both --inputs and --outputs (lists of "
            "columns)"
        )
    return [
        load_recording(p, u=list(args.input_columns), y=list(args.output_columns), dt=args.dt)
        for p in args.recording
    ]


def _model_and_signal(c, signal: str, what: str, output_help: str) -> None:
    """The arguments of a command that runs a model file over a signal file."""
    c.add_argument("model", help="model file written by hystcomp.save")
    c.add_argument(signal, help=f"{what}: CSV, text, .mat or .npz")
    c.add_argument("--column", type=_int_or_name, default=0, help="column or variable (0)")
    c.add_argument("--output", "-o", help=output_help)


def _demo_arguments(c) -> None:
    """The arguments of ``hystcomp demo``."""
    c.add_argument(
        "--out", "-o", default="hystcomp-demo", help="report folder (default hystcomp-demo)"
    )
    c.add_argument("--quick", action="store_true", help="shorter runs (under 15 s)")


def _example_arguments(c) -> None:
    """The arguments of ``hystcomp example``."""
    c.add_argument("--amplitude", type=float, default=2.0, help="triangle amplitude in V")


def _simulate_arguments(c) -> None:
    """The arguments of ``hystcomp simulate``."""
    _model_and_signal(c, "input", "input signal", "CSV file to write (default: stdout)")
    _rezero_argument(c)


def _rezero_argument(c) -> None:
    c.add_argument(
        "--rezero",
        type=float,
        metavar="Y_REST",
        help="re-zero the model first: Y_REST is the position measured at rest under a zero "
        "command (today's sensor zero); the model's output offset moves to predict it",
    )


def _rezeroed(model, args):
    """The model re-zeroed at ``--rezero`` (itself without the option)."""
    if args.rezero is None:
        return model
    from .models import Operator, rezero  # deferred: only this option needs them

    if not isinstance(model, Operator):
        raise CliError(f"--rezero: expected a model file of an operator, got a {model.kind}")
    return rezero(model, args.rezero)


def _compensate_arguments(c) -> None:
    """The arguments of ``hystcomp compensate``."""
    _model_and_signal(
        c, "reference", "desired trajectory", "CSV file for reference, u, predicted output"
    )
    c.add_argument(
        "--delay",
        type=int,
        help="samples the command leads the reference by (default: the model file's "
        "meta delay, which `hystcomp fit -o` saves; 0 without one)",
    )
    _rezero_argument(c)


def _ilc_arguments(c) -> None:
    """The arguments of ``hystcomp ilc``."""
    c.add_argument("--model", help="hysteresis model or stage file (default: built-in stage)")
    c.add_argument("--trajectory", default="ramp", help="ramp, sine, or a CSV/text file")
    c.add_argument("--column", type=_int_or_name, default=0, help="column of the trajectory file")
    c.add_argument("--samples", type=int, default=10_000, help="samples of ramp/sine")
    c.add_argument("--iterations", type=int, default=30, help="trials (default 30)")
    c.add_argument("--rho", type=float, help="learning gain (default: eq. (6)'s largest)")
    c.add_argument("--tol", type=float, help="stop when e_max (%%) falls below this")
    c.add_argument("--dt", type=float, default=2e-4, help="sample time of a model's stage")
    c.add_argument("--noise", type=float, default=0.0, help="sensor noise rms for a model")
    c.add_argument("--output", "-o", help="CSV file for v_d, u, v of the last trial")


def _rc_arguments(c) -> None:
    """The arguments of ``hystcomp rc``."""
    c.add_argument("--plant", help="DiscreteTF or Cascade model file (default: built-in stage)")
    c.add_argument("--num", type=float, nargs="+", help="G numerator in powers of z^-1")
    c.add_argument("--den", type=float, nargs="+", help="G denominator in powers of z^-1")
    c.add_argument("--dt", type=float, default=1e-4, help="sample time with --num/--den")
    c.add_argument("--kp", type=float, default=0.015)
    c.add_argument("--ki", type=float, default=0.015)
    c.add_argument("--kd", type=float, default=0.06)
    c.add_argument("--k-rc", type=float, default=1.5, help="RC gain")
    c.add_argument("--cutoff", type=float, default=250.0, help="Q cut-off in Hz")
    c.add_argument("--m1", type=int, default=6)
    c.add_argument("--m2", type=int, default=0)
    c.add_argument("--frequency", type=float, default=25.0, help="triangle frequency in Hz")
    c.add_argument("--amplitude", type=float, default=4.0)
    c.add_argument("--periods", type=int, default=40)


def _excite_arguments(c) -> None:
    """The arguments of ``hystcomp excite``."""
    c.add_argument("--dt", type=float, required=True, help="sample time of the stage's loop (s)")
    c.add_argument("--u-min", type=float, required=True, help="lowest command")
    c.add_argument("--u-max", type=float, required=True, help="highest command")
    c.add_argument("--seed", type=int, default=0, help="seed of the multisine's phases")
    c.add_argument(
        "--bandwidth",
        type=float,
        default=None,
        help="top multisine line, fraction of Nyquist (0.5; with --inputs 0.94)",
    )
    c.add_argument("--creep", action="store_true", help="append 60 s of held steps (creep)")
    c.add_argument(
        "--layout",
        type=int,
        default=2,
        choices=(1, 2),
        help="2: start at rest with a ramp and a quiet hold; 1: the earlier signal",
    )
    c.add_argument("--u-rest", type=float, help="the command at rest (default: --u-min)")
    c.add_argument(
        "--amplitude", type=float, default=0.5, help="multisine peak, fraction of the half range"
    )
    c.add_argument("--slew", type=float, help="largest slew rate, command units per second")
    c.add_argument("--output", "-o", help="CSV file to write (default: stdout)")
    c.add_argument(
        "--inputs",
        type=int,
        help="orthogonal multisines for this many inputs instead, OUT-1.csv, OUT-2.csv, ... "
        "(t, u1..um each)",
    )
    c.add_argument(
        "--realisations", type=int, default=2, help="--inputs: phase realisations (m files each)"
    )
    c.add_argument("--periods", type=int, default=3, help="--inputs: periods an experiment")
    c.add_argument("--period", type=int, default=4096, help="--inputs: samples a period")


def _design_arguments(c) -> None:
    """The arguments of ``hystcomp design``."""
    c.add_argument(
        "recording",
        nargs="+",
        help="the recorded excitation: CSV with t, u, y (or .mat, .npz); with --inputs and "
        "--outputs, one file an experiment (hystcomp excite --inputs writes them)",
    )
    _recording_columns(c)
    _axes_columns(c)
    c.add_argument(
        "--per-axis",
        action="store_true",
        help="with --inputs: one single-axis design per axis, no decoupling (the baseline)",
    )
    c.add_argument("--dt", type=float, help="sample time (s), if the recording has no t")
    c.add_argument(
        "--frequency",
        type=_finite_float,
        nargs="+",
        required=True,
        help="triangle scan frequency (Hz); several: one identification, a controller "
        "each (OUT-25Hz.json, ...)",
    )
    c.add_argument(
        "--robust",
        action="store_true",
        help="tune the PID and the RC gain for the margins with the modes of G moved too "
        "(frequency x0.8/x1.2, damping x0.5/x2)",
    )
    c.add_argument(
        "--damping",
        action="store_true",
        help="tune for the modes of G moved (as --robust) and try notches and a damping loop "
        "(positive position feedback) at the first lightly damped mode of G, kept when it "
        "lowers the worst predicted error with the modes moved",
    )
    c.add_argument(
        "--robustness",
        action="store_true",
        help="also predict the deployed controller with the modes of G at x0.8 and x1.2 "
        "frequency and x0.5 and x2 damping",
    )
    c.add_argument("--no-rc", action="store_true", help="deploy no repetitive controller")
    c.add_argument("--no-compensator", action="store_true", help="deploy no H^-1 feedforward")
    c.add_argument(
        "--feedforward",
        action="store_true",
        help="deploy the periodic dynamic feedforward: the scan's period inverted through G "
        "(the PID+RC+FF row)",
    )
    c.add_argument("--gain-margin", type=float, default=2.0, help="least gain margin (factor)")
    c.add_argument("--phase-margin", type=float, default=45.0, help="least phase margin (deg)")
    c.add_argument(
        "--k-rc-fraction", type=float, default=0.5, help="k_rc as a fraction of its bound"
    )
    c.add_argument(
        "--units", nargs=2, metavar=("IN", "OUT"), help="command and output units, e.g. V um"
    )
    c.add_argument("--output", "-o", help="controller model file to write")
    c.add_argument(
        "--segments", help="the excitation's OUT.segments.json (hystcomp excite writes it)"
    )
    c.add_argument("--report", help="folder for the design report (report.html, report.md)")


def _fit_arguments(c) -> None:
    """The arguments of ``hystcomp fit``."""
    c.add_argument(
        "recording",
        nargs="+",
        help="CSV, text, .mat, .npz or .parquet recording (--model auto: several, each held "
        "out in turn)",
    )
    c.add_argument(
        "--model",
        choices=[*METHODS, "auto", *MIMO_MODELS],
        default=None,
        help="fit method (default pi; linear with --inputs): "
        + "; ".join(f"{m.name}: {m.help}" for m in METHODS.values())
        + "; auto: every hysteresis family, scored by blocked cross-validation, the "
        "simplest within one standard error of the best (fit_best); with --inputs and "
        "--outputs (fit_mimo): linear, the linear part of a stage with several inputs "
        "and outputs; hammerstein, a P-I operator at each input before it; lfr, those "
        "and a stiffness on each lightly damped mode that moves it with amplitude",
    )
    _recording_columns(c)
    _axes_columns(c)
    c.add_argument("--dt", type=float, help="sample time (s)")
    c.add_argument("--n", type=int, default=8, help="plays (pi, pi-free, inverse-play)")
    c.add_argument("--levels", type=int, default=20, help="Preisach grid levels")
    c.add_argument(
        "--order", type=int, default=None, help="dynamics order (2; MIMO: chosen by validation)"
    )
    c.add_argument(
        "--validation",
        type=_fraction,
        default=None,
        help="fraction of the record held out for validation, in [0, 1) (0: none; default "
        "0.25, and for --model auto cross-validation instead)",
    )
    c.add_argument(
        "--folds",
        type=int,
        default=5,
        help="--model auto: folds of the blocked cross-validation (default 5)",
    )
    c.add_argument("--no-progress", action="store_true", help="no progress bar")
    c.add_argument(
        "--units",
        nargs=2,
        metavar=("IN", "OUT"),
        help="units of the input (command) and output, e.g. V um, kept in the model file "
        '(default: the file says "none")',
    )
    c.add_argument("--out", "-o", help="model file to write")
    c.add_argument("--plot", help="PNG: measured and modelled loops and the error over time")


def _sweep_arguments(c) -> None:
    """The arguments of ``hystcomp sweep``."""
    c.add_argument("spec", help="TOML spec: task, [grid], [files], [sample] (docs/sweeps.md)")
    c.add_argument("--output", "-o", required=True, help="results table (.parquet or .csv)")
    c.add_argument("--scheduler", help="Dask scheduler address (default: local processes)")
    c.add_argument("--workers", type=int, help="local processes (default: one per core)")
    c.add_argument("--no-progress", action="store_true", help="no progress bar")


def _subcommand(sub, name, func, text, outputs=None):
    """A subcommand; ``outputs``: the options naming files it writes (checked
    before the work), or () for one that writes a folder's files."""
    c = sub.add_parser(name, help=text, description=text)
    c.add_argument("--json", action="store_true", help="machine-readable output")
    if outputs is not None:
        c.add_argument(
            "--force",
            action="store_true",
            help="replace an output file even if it is write-protected",
        )
    c.set_defaults(func=func, outputs=outputs or ())
    return c


_SUBCOMMANDS = (
    (
        "demo",
        _cmd_demo,
        "both papers' studies end to end; writes report.html/.md",
        (),
        _demo_arguments,
    ),
    (
        "example",
        _cmd_example,
        "Shan & Leang's P-I model and its exact inverse",
        None,
        _example_arguments,
    ),
    (
        "simulate",
        _cmd_simulate,
        "run a saved model over an input signal; CSV out",
        ("output",),
        _simulate_arguments,
    ),
    (
        "compensate",
        _cmd_compensate,
        "feedforward input for a desired trajectory (the model's inverse) and the predicted error",
        ("output",),
        _compensate_arguments,
    ),
    (
        "ilc",
        _cmd_ilc,
        "iterative control (Leang & Devasia) on the built-in stage or a model",
        ("output",),
        _ilc_arguments,
    ),
    ("rc", _cmd_rc, "repetitive-control stability report and simulation", None, _rc_arguments),
    (
        "excite",
        _cmd_excite,
        "an excitation that identifies a stage for design (CSV t,u)",
        ("output",),
        _excite_arguments,
    ),
    (
        "design",
        _cmd_design,
        "identify a recorded stage and design its controller (PID, RC, H^-1) for triangle scans",
        ("output",),
        _design_arguments,
    ),
    (
        "fit",
        _cmd_fit,
        "fit a model to a recording (hystcomp.identify): prints fit "
        "and validation errors, writes the model",
        ("out", "plot"),
        _fit_arguments,
    ),
    (
        "check",
        _cmd_check,
        "a saved model on recordings it was not fitted on: errors raw, re-zeroed at "
        "start-up, and with the session offset removed",
        None,
        _check_arguments,
    ),
    (
        "sweep",
        _cmd_sweep,
        "run a task over the cases of a TOML spec (hystcomp.sweep), locally or on Dask; "
        "resumes an existing results file",
        None,
        _sweep_arguments,
    ),
)
"""The subcommands, in the order ``--help`` lists them: name, the function that runs
it, its help, the options naming files it writes (``None``: none; ``()``: a folder's
files) and the function that adds its arguments."""


def build_parser() -> argparse.ArgumentParser:
    """The ``hystcomp`` command line: ``--version`` and one subcommand per row of
    ``_SUBCOMMANDS``, each with ``--json`` (and ``--force`` when it writes files)."""
    p = _Parser(prog="hystcomp", description="hysteresis compensation for piezo positioners")
    p.add_argument("--version", action="version", version=f"hystcomp {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, func, text, outputs, arguments in _SUBCOMMANDS:
        arguments(_subcommand(sub, name, func, text, outputs))
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        for dest in args.outputs:  # refuse a protected output before the work
            if getattr(args, dest) not in (None, "-"):
                check_target(getattr(args, dest), args.force)
        return int(args.func(args) or 0)
    except KeyboardInterrupt:  # Ctrl-C: a line, not a traceback (each output file is atomic)
        print(f"hystcomp {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `hystcomp simulate ... | head`: the reader left
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except (HystcompError, CliError, OSError, ValueError) as exc:
        msg = " ".join(str(exc).split())
        print(f"hystcomp {args.command}: error: {msg}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
