"""The built-in tasks of :func:`hystcomp.sweep.run`: thin layers over the
studies and fits, whose defaults are the papers' settings (read from the
studies' own signatures, the one place they are written)."""

from __future__ import annotations

import hashlib
import inspect
import json
from pathlib import Path
from typing import Any

import numpy as np

from .._errors import ParameterError


def _defaults(func) -> dict[str, Any]:
    return {
        k: p.default
        for k, p in inspect.signature(func).parameters.items()
        if p.default is not inspect.Parameter.empty
    }


def _hz(f: float) -> str:
    return f"{f:g}hz"


def perturbed_compensator(H, pi_error: float, seed: int):
    """The exact inverse of ``H`` with each P-I weight scaled by
    ``1 + pi_error x_j``, ``x_j`` uniform on [-1, 1] from
    ``numpy.random.default_rng(seed)``: a compensator whose model is wrong by
    up to ``pi_error`` (relative) in every weight.

    Parameters
    ----------
    H : PrandtlIshlinskii
        The stage's P-I model.
    pi_error : float
        The largest relative error of a weight, ``>= 0``.
    seed : int
        Seed of the perturbation.

    Returns
    -------
    RateIndependentOperator
        The perturbed model's inverse.

    Raises
    ------
    ParameterError
        ``pi_error`` is negative or not finite.
    """
    from ..models import PrandtlIshlinskii  # deferred: loads the core

    if not (isinstance(pi_error, int | float) and 0.0 <= pi_error < np.inf):
        raise ParameterError(f"pi_error: expected a relative error >= 0, got {pi_error!r}")
    if pi_error == 0:
        return H.inverse()
    p = H.params()
    x = np.random.default_rng(seed).uniform(-1.0, 1.0, p["weights"].size)
    p["weights"] = p["weights"] * (1.0 + pi_error * x)
    return PrandtlIshlinskii(**p).inverse()


def repetitive(
    k_rc: float | None = None,
    cutoff_hz: float | None = None,
    m1: int | None = None,
    m2: int | None = None,
    kp: float | None = None,
    ki: float | None = None,
    kd: float | None = None,
    frequency_hz: float | None = None,
    resonance_scale: float = 1.0,
    damping_scale: float = 1.0,
    gain_scale: float = 1.0,
    pi_error: float = 0.0,
    controller: str = "PID+RC+H^-1",
    amplitude: float | None = None,
    duration: float | None = None,
    noise_rms: float = 0.0,
    seed: int = 0,
) -> dict[str, Any]:
    """The built-in task ``"repetitive"``: one row of Shan & Leang's Table I on
    the built-in repetitive stage, perturbed.

    The stage's flexure mode (:func:`hystcomp.stages.flexure`) has its natural
    frequency, damping ratio and static gain scaled by ``resonance_scale``,
    ``damping_scale`` and ``gain_scale``; the compensator ``H^-1`` inverts the
    stage's P-I model with its weights perturbed by up to ``pi_error``
    (:func:`perturbed_compensator`, drawn from ``seed``). Settings left
    ``None`` are the papers' (those of :func:`hystcomp.studies.repetitive`:
    k_rc = 1.5, Q cut-off 250 Hz, m1 = 6, m2 = 0, PID gains Kp = 1, Ki = 1,
    Kd = 4 on the sensor, triangles of 4 um at 5, 10 and 25 Hz for 3 s).

    Parameters
    ----------
    k_rc, cutoff_hz, m1, m2 : float or int, optional
        The RC's gain, Q's cut-off (Hz) and leads (samples).
    kp, ki, kd : float, optional
        The paper's PID gains (before the sensor gain).
    frequency_hz : float, optional
        One scan frequency, Hz (``None``: 5, 10 and 25).
    resonance_scale, damping_scale, gain_scale : float, optional
        Factors on the stage's flexure.
    pi_error : float, optional
        Relative error of the compensator's P-I weights.
    controller : str, optional
        The Table I row: ``"PID"``, ``"PID+H^-1"``, ``"PID+RC"`` or
        ``"PID+RC+H^-1"``.
    amplitude, duration : float, optional
        The scan's amplitude (um) and length (s).
    noise_rms : float, optional
        Sensor noise, um rms, drawn from ``seed``.
    seed : int, optional
        The case's seed.

    Returns
    -------
    dict
        Per frequency ``F`` (columns named like ``e_max_25hz``): ``e_max_F``,
        ``e_rms_F`` (percent of range, steady state; inf when the loop
        diverged), ``converge_s_F`` (None when it never converged),
        ``k_rc_max_F`` (the exact stability bound on the perturbed stage);
        and ``k_rc_max`` (the smallest), ``ok`` (the RC is inside its bound at
        every frequency, the loop without RC is stable, no loop diverged).

    Raises
    ------
    ParameterError
        A setting the stage, the RC or the study refuses.
    """
    from ..stages import flexure, repetitive_stage  # deferred: the core
    from ..studies import repetitive as study  # deferred: loads the core

    given = dict(
        k_rc=k_rc, cutoff_hz=cutoff_hz, m1=m1, m2=m2, amplitude=amplitude, duration=duration
    )
    settings = {k: _defaults(study)[k] if v is None else v for k, v in given.items()}
    gains = {k: v for k, v in dict(kp=kp, ki=ki, kd=kd).items() if v is not None}
    mode = _defaults(flexure)
    stage = repetitive_stage(
        dynamics=flexure(
            f_n=mode["f_n"] * resonance_scale,
            zeta=mode["zeta"] * damping_scale,
            gain=mode["gain"] * gain_scale,
            delay=mode["delay"],
            dt=mode["dt"],
        )
    )
    frequencies = _defaults(study)["frequencies"] if frequency_hz is None else (frequency_hz,)
    out = study(
        stage,
        frequencies=frequencies,
        noise_rms=noise_rms,
        seed=seed,
        controllers=(controller,),
        pid=stage.paper_pid(**gains),
        compensator=perturbed_compensator(stage.H, pi_error, seed),
        diverged="row",
        **settings,
    )
    metrics: dict[str, Any] = {}
    ok = True
    for row in out.rows:
        f = row["frequency_hz"]
        st = out.stability[f]
        metrics[f"e_max_{_hz(f)}"] = row["e_max"]
        metrics[f"e_rms_{_hz(f)}"] = row["e_rms"]
        metrics[f"converge_s_{_hz(f)}"] = row["converge_s"]
        metrics[f"k_rc_max_{_hz(f)}"] = st.k_rc_max
        ok = ok and bool(st.ok) and bool(np.isfinite(row["e_max"]))
    metrics["k_rc_max"] = min(st.k_rc_max for st in out.stability.values())
    metrics["ok"] = ok
    return metrics


def iterative(
    trajectory: str = "ramp",
    u0: str = "zero",
    gain: str = "eq6",
    iterations: int | None = None,
    decay_from: int | None = None,
    noise_rms: float | None = None,
    seed: int = 0,
) -> dict[str, Any]:
    """The built-in task ``"iterative"``: one run of Leang & Devasia's
    iterative-control study (:func:`hystcomp.studies.iterative`) on the
    built-in Preisach stage with the case's seed for its sensor noise.

    Parameters
    ----------
    trajectory : str, optional
        ``"ramp"`` or ``"sine"``.
    u0 : str, optional
        ``"zero"`` or ``"model"`` (the model-based start).
    gain : str, optional
        ``"eq6"``, ``"paper"`` (from ``u0 = "zero"`` only) or ``"harmonic"``
        (the ramp from the model-based start only).
    iterations : int, optional
        Updates (``None``: the study's 100).
    decay_from : int, optional
        Where the harmonic gain starts decaying (``None``: the study's 10).
    noise_rms : float, optional
        Sensor noise, um rms (``None``: the stage's 0.02).
    seed : int, optional
        The case's seed.

    Returns
    -------
    dict
        After the last update: ``e_max``, ``e_rms`` (measured) and
        ``true_e_max``, ``true_e_rms`` (noise-free), percent of the range of
        ``v_d``; their values at the first trial (``e_max_0``,
        ``true_e_max_0``); the best ``true_e_max_min``; ``rho`` (V/um).

    Raises
    ------
    ParameterError
        An unknown trajectory, start or gain, or a combination the study
        does not run.
    """
    from ..stages import iterative_stage  # deferred: loads the core
    from ..studies import iterative as study  # deferred: loads the core

    defaults = _defaults(study)
    iterations = defaults["iterations"] if iterations is None else iterations
    decay = defaults["decay_from"] if decay_from is None else decay_from
    if gain not in ("eq6", "paper", "harmonic"):
        raise ParameterError(f"gain: expected 'eq6', 'paper' or 'harmonic', got {gain!r}")
    if gain == "paper" and u0 != "zero":
        raise ParameterError("u0: the 'paper' gain runs from u0 = 'zero' only")
    if gain == "harmonic" and (trajectory, u0) != ("ramp", "model"):
        raise ParameterError("gain: the 'harmonic' gain runs on the ramp from u0 = 'model' only")
    res = study(
        iterative_stage(seed=seed, noise_rms=noise_rms),
        iterations=iterations,
        trajectories=(trajectory,),
        starts=(u0,),
        paper_gain=gain == "paper",
        decay_from=decay if gain == "harmonic" else None,
        seed=seed,
    )
    r = res.run(trajectory, u0, gain)
    return dict(
        e_max=float(r["e_max"][-1]),
        e_rms=float(r["e_rms"][-1]),
        true_e_max=float(r["true_e_max"][-1]),
        true_e_rms=float(r["true_e_rms"][-1]),
        e_max_0=float(r["e_max"][0]),
        true_e_max_0=float(r["true_e_max"][0]),
        true_e_max_min=float(np.min(r["true_e_max"])),
        rho=float(r["rho"]),
    )


def fit(
    recording: str,
    method: str = "pi",
    n: int = 8,
    levels: int = 20,
    order: int = 2,
    validation: float = 0.25,
    dt: float | None = None,
    u: str | int | None = None,
    y: str | int | None = None,
    out_dir: str | None = None,
    seed: int = 0,
) -> dict[str, Any]:
    """The built-in task ``"fit"``: fit a model to one recording
    (:func:`hystcomp.identify.fit`, the defaults of ``hystcomp fit``) and save
    it as a model file.

    The file is ``STEM.METHOD.KEY.json`` in ``out_dir`` (``None``: beside the
    recording), where ``KEY`` is 10 hex digits of the SHA-256 of the
    recording's absolute path and the fit's settings: two cases never share a
    file (recordings of one name in different folders, ``a.csv`` beside
    ``a.mat``, one recording fitted with other settings), and a recomputed case
    rewrites its own file (atomically, with the same content).

    Parameters
    ----------
    recording : str
        The recording (CSV, text, .mat or .npz; see
        :func:`hystcomp.load_recording`).
    method : str, optional
        A fit method of :data:`hystcomp.identify.METHODS`.
    n, levels, order : int, optional
        Plays, Preisach levels, dynamics order (as the method takes them).
    validation : float, optional
        Fraction held out for validation (0: none).
    dt : float, optional
        Sample time, seconds (``None``: from the recording's time column).
    u, y : str or int, optional
        The input and output columns (``None``: the recording's defaults).
    out_dir : str, optional
        Folder of the model file (``None``: the recording's).
    seed : int, optional
        The case's seed (the fits are deterministic and do not use it).

    Returns
    -------
    dict
        ``e_max``, ``e_rms``, ``val_e_max``, ``val_e_rms`` (percent of output
        range), ``converged``, ``samples``, ``kind`` (the model's kind) and
        ``model_file`` (its path).

    Raises
    ------
    ParameterError
        An unknown method, or a recording the fit refuses.
    ModelFileError
        The recording cannot be read.
    """
    from .. import identify  # deferred: scipy.optimize is slow to import
    from ..io import save  # deferred: loads the core

    rec = identify.load_recording(recording, u=u, y=y, dt=dt)
    f = identify.fit(
        method,
        rec.u,
        rec.y,
        rec.dt,
        validation=validation if validation and validation > 0 else None,
        n=n,
        levels=levels,
        order=order,
    )
    path = Path(recording)
    target = (Path(out_dir) if out_dir is not None else path.parent) / _model_file_name(
        path, method, dict(n=n, levels=levels, order=order, validation=validation, dt=dt, u=u, y=y)
    )
    save(f.model, target)
    return dict(
        e_max=f.e_max,
        e_rms=f.e_rms,
        val_e_max=f.val_e_max,
        val_e_rms=f.val_e_rms,
        converged=bool(f.success),
        samples=len(rec),
        kind=f.model.kind,
        model_file=str(target),
    )


def _model_file_name(recording: Path, method: str, settings: dict[str, Any]) -> str:
    """The name of the fit task's model file: the recording's stem, the method
    and a key of the recording's absolute path and the settings."""
    key = json.dumps([str(recording.resolve()), method, sorted(settings.items())], default=str)
    return f"{recording.stem}.{method}.{hashlib.sha256(key.encode()).hexdigest()[:10]}.json"


TASKS = {"repetitive": repetitive, "iterative": iterative, "fit": fit}
"""The built-in tasks by name."""
