"""Pieces every fit shares: the fit result, error metrics, input checks,
warm-up, delay and train/validation split."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._errors import ParameterError
from .._metrics import percent_errors
from .._plot import rendered
from .._validate import as_1d, as_int
from ..io import atomic_write
from ..models import Affine, Series


def errors(pred: np.ndarray, meas: np.ndarray) -> tuple[float, float]:
    """``(e_max, e_rms)`` of ``pred - meas`` in percent of the range of ``meas``
    (the definition both papers use).

    Parameters
    ----------
    pred : numpy.ndarray
        Predicted output.
    meas : numpy.ndarray
        Measured output, as long, in the same units.

    Returns
    -------
    tuple of float
        ``(e_max, e_rms)``, percent of ``max(meas) - min(meas)`` (NaN when the
        range is zero).
    """
    return percent_errors(pred - meas, float(np.max(meas) - np.min(meas)))


AT_FLOOR = 1.5
"""A model whose e_rms is within this factor of the recording's noise floor is
at the floor: the rest of its error is the sensor's."""

MAX_MAGNITUDE = 1e150
"""Largest value a recording may hold: least squares square the data, and the
square of anything larger overflows a double."""


def check_pair(u, y, *, minimum: int, names=("u", "y")) -> tuple[np.ndarray, np.ndarray]:
    """Both arrays 1-D, finite, of equal length >= ``minimum``; ``u`` not constant."""
    u = as_1d(names[0], u)
    y = as_1d(names[1], y)
    if u.size != y.size:
        raise ParameterError(
            f"{names[1]}: expected as many samples as {names[0]} ({u.size}), got {y.size}"
        )
    if u.size < minimum:
        raise ParameterError(
            f"{names[0]}: expected at least {minimum} samples for this fit, got {u.size}"
        )
    for name, x in zip(names, (u, y), strict=True):
        peak = float(np.max(np.abs(x)))
        if peak > MAX_MAGNITUDE:
            raise ParameterError(
                f"{name}: values up to {peak:.3g}; expected magnitudes below "
                f"{MAX_MAGNITUDE:g} (the fits square the data); rescale the recording "
                "(to volts and micrometres, say): the fitted model scales with it"
            )
    if np.ptp(u) == 0:
        raise ParameterError(f"{names[0]}: the input is constant; nothing can be identified")
    if np.ptp(y) == 0:
        raise ParameterError(f"{names[1]}: the output is constant; nothing can be identified")
    return u, y


def unpack_recording(r, name: str) -> tuple[Any, Any, float | None]:
    """``(u, y, dt)`` of one recording ``r``: a ``(u, y)`` pair (``dt`` None) or an
    object with ``u``, ``y`` and ``dt`` such as :class:`~hystcomp.io.Recording`."""
    if hasattr(r, "u") and hasattr(r, "y"):
        dt = getattr(r, "dt", None)
        return r.u, r.y, None if dt is None else float(dt)
    if isinstance(r, list | tuple) and len(r) == 2:
        return r[0], r[1], None
    raise ParameterError(f"{name}: expected a (u, y) pair or a Recording, got {type(r).__name__}")


def recording_pairs(u, dt=None) -> tuple[list, float | None]:
    """The recordings of ``u`` (a list of ``(u, y)`` pairs or objects with ``u``,
    ``y`` and ``dt`` such as :class:`~hystcomp.io.Recording`), each checked
    (:func:`check_pair`, naming ``u[i]``), and their common sample time: ``dt``
    when given (refused when a recording says otherwise), else the recordings'
    own."""
    raw, dts = unpack_recordings(
        u,
        "u",
        "with y=None, expected a list of recordings ((u, y) pairs or Recording objects),",
    )
    pairs = [
        check_pair(ui, yi, minimum=8, names=(f"u[{i}]", f"y[{i}]"))
        for i, (ui, yi) in enumerate(raw)
    ]
    return pairs, common_dt(dt, dts, "recordings")


def unpack_recordings(items, name: str, expected: str) -> tuple[list, set]:
    """The ``(u, y)`` of each recording of ``items`` (a non-empty list or tuple of
    what :func:`unpack_recording` takes, the i-th named ``name[i]``) and the set of
    sample times they carry; anything else is refused as ``name: expected got
    <type>``."""
    if not isinstance(items, list | tuple) or not items:
        raise ParameterError(f"{name}: {expected} got {type(items).__name__}")
    raw, dts = [], set()
    for i, r in enumerate(items):
        ui, yi, dti = unpack_recording(r, f"{name}[{i}]")
        if dti is not None:
            dts.add(dti)
        raw.append((ui, yi))
    return raw, dts


def common_dt(dt, dts: set, what: str, *, required: bool = False):
    """The one sample time of several ``what`` (``"recordings"``): ``dt`` when
    given (refused when one of their own, ``dts``, says otherwise), else theirs;
    ``None`` when none is known, refused when ``required``."""
    if dt is None:
        if len(dts) > 1:
            raise ParameterError(
                f"dt: the {what} have different sample times ({sorted(dts)}); expected one"
            )
        if not dts and required:
            raise ParameterError(f"dt: expected the sample time (the {what} do not carry one)")
        return dts.pop() if dts else None
    if any(abs(d - float(dt)) > 1e-9 * float(dt) for d in dts):
        raise ParameterError(f"dt: {dt} disagrees with the {what}' own ({sorted(dts)})")
    return dt


def shift(u: np.ndarray, delay: int) -> np.ndarray:
    """``u`` delayed by ``delay`` samples, the first value held before the start."""
    if delay == 0:
        return u
    return np.concatenate([np.full(delay, u[0]), u[:-delay]])


def auto_warmup(u: np.ndarray, tol: float = 0.05) -> int:
    """Samples until the input has visited both its maximum and its minimum
    (within ``tol`` of its range).

    After that, the state of every play (and every Preisach relay) with a
    threshold inside the visited range is fixed by the input alone (wiping out),
    whatever state the stage was in when the recording started.

    Parameters
    ----------
    u : numpy.ndarray
        The recorded input (1-D), command units.
    tol : float, optional
        How close to its extremes the input must come, as a fraction of its range.

    Returns
    -------
    int
        The warm-up, in samples.
    """
    lo, hi = float(np.min(u)), float(np.max(u))
    t = tol * (hi - lo)
    i_hi = int(np.argmax(u >= hi - t))
    i_lo = int(np.argmax(u <= lo + t))
    return max(i_hi, i_lo) + 1


def resolve_warmup(warmup, u: np.ndarray) -> int:
    if isinstance(warmup, str):
        if warmup != "auto":
            raise ParameterError(f"warmup: expected 'auto' or a sample count, got {warmup!r}")
        return auto_warmup(u)
    return as_int("warmup", warmup, minimum=0, maximum=u.size - 2)


def resolve_split(validation, n: int):
    """``(n_train, val)``: ``val`` is None, or ``("tail", None)`` for a fraction
    kept at the end of the record, or ``("pair", (u, y))`` for a separate record."""
    if validation is None:
        return n, None
    if isinstance(validation, tuple | list) and len(validation) == 2:
        return n, ("pair", validation)
    try:
        frac = float(validation)
    except (TypeError, ValueError):
        raise ParameterError(
            "validation: expected None, a fraction in (0, 1) kept at the end of the "
            f"record, or a pair (u_val, y_val); got {type(validation).__name__}"
        ) from None
    if not 0.0 < frac < 1.0:
        raise ParameterError(f"validation: expected a fraction in (0, 1), got {frac}")
    n_train = int(round(n * (1.0 - frac)))
    if n_train < 3 or n - n_train < 3:
        raise ParameterError(
            f"validation: a fraction of {frac:g} of {n} samples leaves {n_train} for the "
            f"fit and {n - n_train} for validation; expected at least 3 in each"
        )
    return n_train, ("tail", None)


def train_mask(train, n: int) -> np.ndarray:
    """The training samples ``train`` names, as a boolean mask of length ``n``.

    Parameters
    ----------
    train : array_like of bool, slice or sequence of slices
        A mask (one flag per sample, true where the cost counts the sample) or
        the slices of the record to train on.
    n : int
        The record's length.

    Returns
    -------
    numpy.ndarray
        Boolean, ``n`` long.

    Raises
    ------
    ParameterError
        Not a mask of ``n`` flags nor slices, or no training sample.
    """
    if isinstance(train, slice):
        train = [train]
    if isinstance(train, list | tuple) and train and all(isinstance(s, slice) for s in train):
        mask = np.zeros(n, bool)
        for s in train:
            mask[s] = True
    else:
        mask = np.asarray(train)
        if mask.dtype != bool or mask.shape != (n,):
            raise ParameterError(
                f"train: expected {n} booleans (one per sample) or slices of the record, "
                f"got {'an array of shape ' + str(mask.shape) + ' and dtype ' + str(mask.dtype)}"
            )
    if not mask.any():
        raise ParameterError("train: names no sample of the record; expected some to fit on")
    return mask


def cost_rows(keep: np.ndarray | None, start: int, stop: int, stride: int = 1):
    """The rows a fit's cost uses: every ``stride``-th sample from ``start`` to
    ``stop`` that ``keep`` keeps (a slice when every sample is kept, so
    contiguous rows stay a view)."""
    if keep is None:
        return slice(start, stop, stride)
    return (np.flatnonzero(keep[start:stop]) + start)[::stride]


def rise_sign(u: np.ndarray, y: np.ndarray) -> float:
    """+1 if the output rises with the input (least-squares slope), else -1."""
    uc = u - u.mean()
    return 1.0 if float(uc @ (y - y.mean())) >= 0 else -1.0


def trained(x: np.ndarray, keep: np.ndarray | None) -> np.ndarray:
    """``x`` at the samples ``keep`` keeps (all of them when it is ``None``):
    what a fit takes its output's range, centre and sign from, so that a
    held-out stretch inside the record tells the fit nothing of its output."""
    return x if keep is None else x[keep]


def row_count(rows, n: int) -> int:
    """How many rows ``rows`` (a slice or an index array) selects of ``n``."""
    return len(range(*rows.indices(n))) if isinstance(rows, slice) else int(rows.size)


def held_rows(val, n_train: int, start: int):
    """The rows of a held-out validation ``val`` (``("tail", None)``: from
    ``n_train`` on; ``("held", mask)``: the masked samples from ``start`` on)."""
    kind, mask = val
    if kind == "tail":
        return slice(n_train, None)
    return np.flatnonzero(mask & (np.arange(mask.size) >= start))


def resolve_train(train, validation, n: int):
    """``(n_train, val, keep)`` of a fit's ``train=`` and ``validation=``.

    Without ``train`` it is :func:`resolve_split`'s split, every training sample
    kept (``keep`` None). With ``train`` (a mask or slices, :func:`train_mask`),
    the model is simulated over the record up to the last training sample
    (``n_train``) and beyond, the cost keeps the samples ``keep`` marks, and the
    held-out samples are the validation (``("held", mask)``), unless a separate
    record ``(u, y)`` is given.
    """
    if train is None:
        n_train, val = resolve_split(validation, n)
        return n_train, val, None
    mask = train_mask(train, n)
    if validation is not None and not (
        isinstance(validation, tuple | list) and len(validation) == 2
    ):
        raise ParameterError(
            "validation: with train= the held-out samples are the validation; give "
            "validation=None or a separate record (u_val, y_val)"
        )
    n_train = int(np.flatnonzero(mask)[-1]) + 1
    keep = None if mask[:n_train].all() else mask[:n_train]
    if validation is not None:
        return n_train, ("pair", validation), keep
    held = ~mask
    return n_train, (("held", held) if np.count_nonzero(held) >= 3 else None), keep


@dataclass(eq=False)
class Fit:
    """The result of a fit.

    Attributes
    ----------
    method : str
        What was fitted, e.g. ``"P-I exponential (n=8)"``.
    model : Model
        The fitted model (a hystcomp operator or linear system): input as
        recorded; its output is the recorded output before the fit's output
        gain and offset (the sensor's scale, sign and zero, which some families
        fit apart: :attr:`deployable` applies them).
    e_max : float
        Training max error of :meth:`predict` against the recorded output, in
        percent of the recorded output range, over the samples after the
        warm-up.
    e_rms : float
        The training rms error, likewise.
    val_e_max : float or None
        The max error on the validation data (``None`` without a split).
    val_e_rms : float or None
        The rms error on the validation data (``None`` without a split).
    delay : int
        The sensor delay in samples that was estimated or given.
    warmup : int
        Samples at the start of the training record that the cost ignored
        (their initial state is unknown).
    drift : float
        Output drift in output units per sample (0 unless ``detrend="linear"``).
    result : scipy.optimize.OptimizeResult or None
        The scipy result (``OptimizeResult`` of ``least_squares``/``lsq_linear``).
    success : bool
        Whether the optimiser reported convergence; ``message`` says why not.
    message : str
        The optimiser's message.
    n_train : int
        Samples of the training part of the record (up to its last training
        sample, when ``train=`` names some).
    n_params : int
        How many coefficients the fit estimated (the optimiser's unknowns).
    noise_floor : float or None
        The recording's noise floor, rms in percent of the output range
        (:func:`~hystcomp.identify.noise_floor`): the e_rms no model can beat.
    val_noise_floor : float or None
        The same noise in percent of the validation data's range (what
        ``val_e_rms`` is percent of).
    info : dict
        Further figures the fit reports (e.g. the delay scan).
    """

    method: str
    model: Any
    e_max: float = math.nan  # filled in from the predictions by finish()
    e_rms: float = math.nan
    val_e_max: float | None = None
    val_e_rms: float | None = None
    delay: int = 0
    warmup: int = 0
    drift: float = 0.0
    result: Any = None
    success: bool = True
    message: str = ""
    n_train: int = 0
    n_params: int = 0
    noise_floor: float | None = None
    val_noise_floor: float | None = None
    info: dict[str, Any] = field(default_factory=dict)
    # what predict() runs: output = gain * sim.simulate(shift(u, delay)) + bias + drift k
    _sim: Any = None
    _gain: float = 1.0
    _bias: float = 0.0
    # the record the errors were computed on (for plot()); not copied
    _data: tuple | None = None
    # the rows of the training cost (a slice or indices into _data's arrays)
    _rows: Any = None
    # (input, error, rows, noise) of the training record, until left is asked for
    _left_from: Any = field(default=None, repr=False)

    @property
    def left(self) -> str | None:
        """The effect the training error follows most, found when first asked
        for and kept in ``info["left"]``.

        ``"rate"``, ``"slow"``, ``"shape"`` or ``"none"`` (the identification
        guide's "what is left"); None without a noise floor.
        """
        if "left" not in self.info and self._left_from is not None:
            from ._noise import residual_effect  # deferred: scipy.signal loads with it

            self.info["left"] = residual_effect(*self._left_from)
            self._left_from = None
        return self.info.get("left")

    def predict(self, u) -> np.ndarray:
        """The recorded output the fitted model predicts for the input ``u``.

        For :func:`fit_inverse_play` the fitted model is the compensator, which
        maps the recorded output to the input: its ``predict`` takes the output
        ``y`` and returns the input, and its ``e_max``/``e_rms`` are in percent
        of the input range (``info["comparison"]`` puts them beside the exact
        inverse of the forward fit, ``info["forward"]``).

        ``u`` is taken to start at the same instant (and the same state of the
        stage) as the training record: the delay, offset, sign, drift and
        initial state of the fit are all applied.

        Parameters
        ----------
        u : array_like
            The input (1-D), command units as recorded (for
            :func:`fit_inverse_play`, the output).

        Returns
        -------
        numpy.ndarray
            One predicted sample per input sample, in recorded output units.
        """
        u = as_1d("u", u)
        out = self._sim.simulate(shift(u, self.delay))
        if self._gain != 1.0:
            out = self._gain * out
        if self._bias != 0.0:
            out = out + self._bias
        if self.drift != 0.0:
            out = out + self.drift * np.arange(u.size)
        return out

    @property
    def deployable(self):
        """The model to save and deploy (a :class:`~hystcomp.Series` or
        :attr:`model` itself): :attr:`model` followed by the fit's
        output gain and offset, ``Series(model, Affine(gain, offset))`` (the
        model alone when they are 1 and 0). It is a plain model file that
        Python and C run alike, and its output is :meth:`predict`'s for the
        input delayed by :attr:`delay` samples (a file's ``meta.delay``; a
        delay is the loop's, not the compensator's) and without :attr:`drift`
        (a slow change over the record, which is not a property of the stage
        to deploy).
        """
        if self._gain == 1.0 and self._bias == 0.0:
            return self.model
        return Series(self.model, Affine(self._gain, self._bias))

    @property
    def validation(self) -> dict[str, float] | None:
        """``{"e_max": ..., "e_rms": ...}`` on the validation data, or ``None``."""
        if self.val_e_max is None:
            return None
        return {"e_max": self.val_e_max, "e_rms": self.val_e_rms}

    @property
    def at_floor(self) -> bool | None:
        """Whether the held-out e_rms (the training one without validation) is
        within ``AT_FLOOR`` (1.5) times the noise floor: the model is done, the
        rest of its error is the sensor's (None: no floor known)."""
        floor, e = self._floor_and_error()
        return None if floor is None else bool(e <= AT_FLOOR * floor)

    def _floor_and_error(self):
        """``(floor, e_rms)`` in the same units: the validation's when there is one."""
        if self.val_e_rms is not None:
            floor, e = self.val_noise_floor, self.val_e_rms
        else:
            floor, e = self.noise_floor, self.e_rms
        return (floor if floor is not None and floor > 0 else None), e

    def floor_report(self) -> str:
        """One line: the noise floor, how far the model's e_rms is above it, and
        the effect left in its error when it is not at the floor.

        Returns
        -------
        str
            The line (the CLI's fit report and :meth:`summary` show it).
        """
        from ._noise import EFFECTS  # deferred: scipy.signal loads with it

        if self.at_floor is None:
            return "noise floor: not known in the units of these errors"
        floor, e = self._floor_and_error()
        which = "training" if self.val_e_rms is None else "validation"
        head = f"noise floor {floor:.3f} % rms; {which} e_rms {e:.3f} % is {e / floor:.1f}x it"
        if self.at_floor:
            return f"{head}: at the floor (within {AT_FLOOR:g}x), the rest is sensor noise"
        return f"{head}; left: {EFFECTS[self.left or 'none']}"

    def summary(self) -> str:
        """A few lines: method, errors, delay, warm-up, convergence.

        Returns
        -------
        str
            The summary (also ``str(fit)``).
        """
        lines = [f"{self.method} fit: {self.n_train} training samples"]
        lines.append(f"  train      e_max {self.e_max:7.3f} %   e_rms {self.e_rms:7.3f} %")
        if self.val_e_max is not None:
            lines.append(
                f"  validation e_max {self.val_e_max:7.3f} %   e_rms {self.val_e_rms:7.3f} %"
            )
        lines.append(f"  {self.floor_report()}")
        lines.append(f"  delay {self.delay} samples, warm-up {self.warmup} samples")
        if self.drift:
            lines.append(f"  drift {self.drift:.4g} per sample")
        for k, v in self.info.items():
            if isinstance(v, float | int | str):
                lines.append(f"  {k}: {v:.6g}" if isinstance(v, float) else f"  {k}: {v}")
        if not self.success:
            lines.append(f"  NOT CONVERGED: {self.message}")
        lines.append(f"  model: {self.model!r}")
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.summary()

    def plot(self, u=None, y=None, *, dt: float | None = None, path=None):
        """Measured and modelled loops (output against input) and the error
        over time, on the fit's own record (or on ``u``, ``y``). Returns the
        matplotlib figure; with ``path``, also saves it there.

        The samples before the warm-up are drawn faint; the validation tail of
        a split record is marked.

        Parameters
        ----------
        u, y : array_like, optional
            Another record to draw (input and output, same length).
        dt : float, optional
            Sample time in seconds, for a time axis (else sample numbers).
        path : str or pathlib.Path, optional
            Where to save the figure (written atomically; format from the suffix).

        Returns
        -------
        matplotlib.figure.Figure
            The figure, two axes.

        Raises
        ------
        ParameterError
            No ``u`` given for a fit that holds no record, or an invalid record.
        """
        import matplotlib.pyplot as plt  # deferred: matplotlib is optional

        if u is None:
            if self._data is None:
                raise ParameterError("u: this fit holds no record; pass u and y")
            u, y, start = self._data
            n_train = self.n_train
        else:
            u, y = check_pair(u, y, minimum=2)
            start, n_train = max(self.warmup, self.delay), u.size
        pred = self.predict(u)
        t = np.arange(u.size) * (dt or 1.0)
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
        ax1.plot(u[:start], y[:start], color="0.8", lw=0.8)
        ax1.plot(u[start:], y[start:], lw=1.0, label="measured")
        ax1.plot(u[start:], pred[start:], lw=1.0, ls="--", label="model")
        ax1.set_xlabel("input")
        ax1.set_ylabel("output")
        ax1.legend()
        ax1.set_title(self.method)
        span = float(np.ptp(y[start:])) or 1.0
        e = (pred - y) / span * 100
        ax2.plot(t[:start], e[:start], color="0.8", lw=0.8)
        ax2.plot(t[start:], e[start:], lw=0.8)
        if n_train < u.size:
            ax2.axvline(t[n_train], color="k", ls=":", lw=1)
            ax2.text(t[n_train], ax2.get_ylim()[1], " validation", va="top")
        ax2.set_xlabel("time (s)" if dt else "sample")
        ax2.set_ylabel("error (% of range)")
        ax2.set_title(f"train e_max {self.e_max:.2f} %, e_rms {self.e_rms:.2f} %")
        fig.tight_layout()
        if path is not None:
            atomic_write(path, rendered(fig, path))
        return fig

    def __repr__(self) -> str:
        val = "" if self.val_e_max is None else f", val_e_max={self.val_e_max:.3g}"
        return f"Fit({self.method}, e_max={self.e_max:.3g}, e_rms={self.e_rms:.3g}{val})"


GRAM_RIDGE = 1e-10
"""The ridge, relative to the mean diagonal, that :func:`bounded_lstsq` adds to a
Gram matrix before factoring it."""


def bounded_lstsq(M: np.ndarray, b: np.ndarray, lb, *, square: bool = False):
    """``(x, result)``: ``min |M x - b|`` subject to ``x >= lb``, by
    ``scipy.optimize.lsq_linear``'s BVLS on ``M`` with its columns scaled to unit
    norm (zero columns left as they are), so the solver sees comparable
    magnitudes. ``square``: on the triangular factor ``R`` of the scaled ``M``
    (``M = Q R``) instead, the same minimiser on a square system, for a tall
    ``M``."""
    from scipy.optimize import lsq_linear  # deferred: scipy.optimize is slow to import

    norms = np.linalg.norm(M, axis=0)
    norms[norms == 0] = 1.0
    Ms = M / norms
    if square:
        G = Ms.T @ Ms
        try:
            R = np.linalg.cholesky(G).T
        except np.linalg.LinAlgError:
            # a ridge at rounding level keeps the factor defined when columns repeat
            # (cells or plays the input never separates); the cost moves by ~1e-10
            G[np.diag_indices_from(G)] += GRAM_RIDGE * max(float(np.trace(G)), 1.0) / G.shape[0]
            R = np.linalg.cholesky(G).T
        Ms, b = R, np.linalg.solve(R.T, Ms.T @ b)
    res = lsq_linear(Ms, b, bounds=(lb * norms, np.inf), method="bvls")
    return res.x / norms, res


def fit_from(method: str, model, result, *, success=None, message=None, **fields) -> Fit:
    """The :class:`Fit` of ``model`` (what :meth:`Fit.predict` runs) from the
    optimiser's ``result``, its errors still to fill in (:func:`finish`).

    ``success`` and ``message`` default to the result's own (``least_squares``
    and ``lsq_linear`` both report success as ``status > 0``); ``fields`` are the
    other :class:`Fit` fields (``delay``, ``warmup``, ``info``, ``_gain``, ...).
    """
    if success is None:
        success = bool(result.success)
    if message is None:
        message = str(result.message)
    fields.setdefault("n_params", int(np.size(getattr(result, "x", ()))))
    info = fields.setdefault("info", {})
    if getattr(result, "x", None) is not None:
        info.setdefault("solution", np.asarray(result.x, float))
    return Fit(
        method=method,
        model=model,
        result=result,
        success=success,
        message=message,
        _sim=model,
        **fields,
    )


def _diverged(fit: Fit, n_train: int, val, exc: Exception) -> Fit:
    """``fit`` marked as a model whose predictions do not stay finite: errors
    infinite, ``success`` false, the reason in ``message``."""
    fit.e_max = fit.e_rms = math.inf
    if val is not None:
        fit.val_e_max = fit.val_e_rms = math.inf
    fit.n_train = n_train
    fit.success = False
    fit.message = f"{fit.message}; its predictions diverge ({exc})"
    return fit


def finish(
    fit: Fit,
    u_all: np.ndarray,
    y_all: np.ndarray,
    n_train: int,
    start: int,
    val,
    val_warmup="auto",
    keep: np.ndarray | None = None,
) -> Fit:
    """Fill in the training and validation errors of ``fit`` from its predictions.

    The training errors are over the cost's rows (:func:`cost_rows` of ``keep``
    from ``start`` to ``n_train``); the validation's over the held-out tail, the
    held-out samples after ``start`` (``("held", mask)``) or a separate record.
    A record that does not move after its warm-up identifies nothing: its errors
    would be NaN (percent of a zero range), so it is refused instead.
    """
    rows = cost_rows(keep, start, n_train)
    for name, x in (("u", u_all), ("y", y_all)):
        if row_count(rows, u_all.size) < 2 or np.ptp(x[rows]) == 0:
            raise ParameterError(
                f"{name}: constant after the warm-up (samples {start} to {n_train} of the "
                "training part); nothing can be identified from it: record an excitation "
                "that keeps moving after it has visited its extremes"
            )
    try:
        pred = fit.predict(u_all)
    except ParameterError as exc:  # a diverging model (an unstable G): no finite errors
        return _diverged(fit, n_train, val, exc)
    fit.e_max, fit.e_rms = errors(pred[rows], y_all[rows])
    fit.n_train = n_train
    fit._data = (u_all, y_all, start)
    fit._rows = rows
    note_noise_floor(fit, u_all, y_all, pred, rows)
    if val is None:
        return fit
    kind, pair = val
    if kind in ("tail", "held"):
        held = held_rows(val, n_train, start)
        if row_count(held, u_all.size) < 2 or np.ptp(y_all[held]) == 0:
            raise ParameterError(
                "validation: the held-out output is constant or too short; its errors "
                "would be percent of a zero range"
            )
        fit.val_e_max, fit.val_e_rms = errors(pred[held], y_all[held])
        fit.info["validation_samples"] = row_count(held, u_all.size)
        if fit.noise_floor is not None:
            fit.val_noise_floor = fit.noise_floor * float(np.ptp(y_all[rows]) / np.ptp(y_all[held]))
    else:
        uv, yv = check_pair(pair[0], pair[1], minimum=3, names=("u_val", "y_val"))
        w = resolve_warmup(val_warmup, uv)
        w = max(w, fit.delay)
        pv = fit.predict(uv)
        fit.val_e_max, fit.val_e_rms = errors(pv[w:], yv[w:])
        fit.val_noise_floor = _percent_floor(yv, float(np.ptp(yv[w:])))
        # reported, not removed: a re-zeroed sensor shows up here
        fit.info["validation_mean_error"] = float(np.mean(pv[w:] - yv[w:]))
        fit.info["validation_samples"] = int(uv.size - w)
        fit.info["validation_warmup"] = int(w)
    return fit


def note_noise_floor(fit: Fit, u, y, pred, rows) -> None:
    """``fit.noise_floor``, the recorded output's noise floor in percent of the
    range the training errors are percent of (None when the record is too short
    to tell), and what :attr:`Fit.left` needs to name the effect the training
    error follows most (found when first asked for)."""
    fit.noise_floor = _percent_floor(y, float(np.ptp(y[rows])))
    if fit.noise_floor is not None:
        fit._left_from = (u, pred - y, rows, fit.noise_floor * float(np.ptp(y[rows])) / 100.0)


def _percent_floor(y, span: float) -> float | None:
    """The noise floor of ``y`` in percent of ``span`` (None when ``y`` is too
    short to tell)."""
    from ._noise import noise_floor  # deferred: scipy.signal loads with it

    try:
        return 100.0 * noise_floor(y) / span
    except ParameterError:
        return None
