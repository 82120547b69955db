"""Input conversion shared by every wrapper: convert once, name what is wrong."""

from __future__ import annotations

import math
import numbers

import numpy as np

from . import _core
from ._errors import ParameterError, TrialError


def to_float_array(name: str, x, what: str, ndim: int | None = None) -> np.ndarray:
    """``x`` as a contiguous float64 array (no copy when it already is one);
    complex values are refused rather than silently cut to their real part, and
    with ``ndim`` the shape is checked before anything is converted (a scalar
    is not a 1-D array)."""
    try:
        a = _plain_array(name, x, what)
        if ndim is not None and a.ndim != ndim:
            raise ParameterError(f"{name}: expected {what}, got shape {a.shape}")
        return np.ascontiguousarray(a, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as exc:
        if isinstance(exc, ParameterError):
            raise
        raise ParameterError(f"{name}: expected {what} ({exc})") from None


_NOT_REAL = {
    "c": "complex values (take .real or abs() first, whichever you mean)",
    "b": "booleans (convert them to numbers first, e.g. .astype(float))",
    "M": "datetime64 values (times are not signal values; pass seconds as floats)",
    "m": "timedelta64 values (pass seconds as floats, e.g. td / np.timedelta64(1, 's'))",
}
"""The array kinds that numpy would turn into floats but are not plain real
numbers, with what to do instead: refused, never converted silently."""


def _plain_array(name: str, x, what: str) -> np.ndarray:
    """``np.asarray(x)``, refusing what is not an array of plain real numbers:
    complex, boolean, date and time values, and a masked array with masked
    elements (its mask would be dropped)."""
    if isinstance(x, np.ma.MaskedArray):
        if np.ma.is_masked(x):
            raise ParameterError(
                f"{name}: expected {what}, got a masked array with "
                f"{int(np.ma.count_masked(x))} masked elements (fill them, "
                "e.g. .filled(value), or drop them, e.g. .compressed(), first)"
            )
        x = np.ma.getdata(x)
    a = np.asarray(x)
    reason = _NOT_REAL.get(a.dtype.kind)
    if reason is not None:
        raise ParameterError(f"{name}: expected {what}, got {reason}")
    return a


def first_nonfinite(a: np.ndarray) -> int | None:
    """Index of the first NaN or infinite element of the float array ``a``
    (in C order), or ``None`` when every element is finite.

    A contiguous 1-D float64 array (what :func:`as_1d` and every block output
    are) is read once by the core, without the temporaries of
    ``np.isfinite(a).all()``.
    """
    if a.ndim == 1 and a.dtype == np.float64 and a.flags.c_contiguous:
        return _core.first_nonfinite(a)
    bad = np.flatnonzero(~np.isfinite(a))
    return int(bad[0]) if bad.size else None


def as_1d(name: str, x, *, allow_empty: bool = False, finite: bool = True) -> np.ndarray:
    """Return ``x`` as a contiguous 1-D float64 array of finite values.

    The array is not copied when it already is one. With ``finite=False`` the
    values are not checked (for a caller whose core run checks them).
    """
    if isinstance(x, (str, bytes)):
        raise ParameterError(f"{name}: expected a 1-D array of numbers, got a string")
    a = to_float_array(name, x, "a 1-D array of numbers", ndim=1)
    if a.size == 0 and not allow_empty:
        raise ParameterError(f"{name}: expected at least one element, got an empty array")
    bad = first_nonfinite(a) if finite else None
    if bad is not None:
        raise ParameterError(f"{name}: expected finite numbers, element {bad} is {a[bad]}")
    return a


def as_state(x) -> np.ndarray:
    """A state vector to assign (``state``): 1-D, numbers, possibly empty."""
    return as_1d("state", x, allow_empty=True)


def as_columns(name: str, a: np.ndarray, m: int, expected: str, column: str | None = None):
    """The float array ``a`` as ``(n, m)``, one column per channel: a 1-D ``a`` is
    one column when ``m = 1``; any other shape is refused as ``name: expected
    <expected>, got shape ...``. With ``column`` (``"input"``), a NaN or infinite
    value is refused naming its sample and its ``column``."""
    if a.ndim == 1 and m == 1:
        a = a.reshape(-1, 1)
    if a.ndim != 2 or a.shape[1] != m:
        raise ParameterError(f"{name}: expected {expected}, got shape {a.shape}")
    bad = None if column is None else first_nonfinite(a)
    if bad is not None:
        k, i = np.unravel_index(bad, a.shape)
        raise ParameterError(
            f"{name}: expected finite numbers, sample {k} of {column} {i} is {a[k, i]}"
        )
    return a


def frozen(a: np.ndarray) -> np.ndarray:
    """``a`` as a model's parameter array: read-only, and a private copy unless
    it already is read-only (so the caller's own array stays writable and
    changing it later does not change the model)."""
    if a.flags.writeable:
        a = a.copy()
        a.flags.writeable = False
    return a


def as_float(name: str, x) -> float:
    """Return ``x`` as a finite Python float."""
    if isinstance(x, bool | np.bool_) or not isinstance(x, numbers.Real | np.ndarray):
        raise ParameterError(f"{name}: expected a real number, got {type(x).__name__}")
    if isinstance(x, np.ndarray):
        x = _plain_array(name, x, "a real number")
    try:
        v = float(x)
    except OverflowError:  # an int too large for a float (e.g. 10**400 in a file)
        raise ParameterError(
            f"{name}: expected a finite number, got an integer beyond float range"
        ) from None
    except (TypeError, ValueError):
        raise ParameterError(f"{name}: expected a real number, got {x!r}") from None
    if not math.isfinite(v):
        raise ParameterError(f"{name}: expected a finite number, got {v}")
    return v


INT64_MAX = (1 << 63) - 1
"""Largest integer any parameter takes: integers travel through model files
and the C ABI as 64-bit values (a 400-digit count is junk, not a setting)."""


def as_int(name: str, x, *, minimum: int | None = None, maximum: int | None = None) -> int:
    """Return ``x`` as an int within the given bounds (at most INT64_MAX).

    Python and numpy integers are taken; booleans and floats (even integral
    ones, such as ``2.0``) are refused."""
    maximum = INT64_MAX if maximum is None else min(maximum, INT64_MAX)
    if isinstance(x, bool | np.bool_) or not isinstance(x, numbers.Integral):
        # A float, even 2.0, is refused: a count given as a float is most often a
        # computed value that was meant to be rounded one way or the other.
        raise ParameterError(f"{name}: expected an integer, got {x!r}")
    v = int(x)
    if minimum is not None and v < minimum:
        raise ParameterError(f"{name}: expected an integer >= {minimum}, got {v}")
    if maximum is not None and v > maximum:
        raise ParameterError(f"{name}: expected an integer <= {maximum}, got {v}")
    return v


def apart(a: float, b: float) -> tuple[str, str]:
    """``a`` and ``b`` formatted with the fewest significant digits (at least 6,
    at most 17) that tell them apart, for messages about two values that differ:
    ``1e-4`` and ``1.0000001e-4`` must not both print as ``0.0001``."""
    for digits in range(6, 18):
        sa, sb = f"{a:.{digits}g}", f"{b:.{digits}g}"
        if sa != sb:
            return sa, sb
    return repr(a), repr(b)


def frequencies(omega, n: int, dt: float) -> np.ndarray:
    """The frequencies (rad/s) of a frequency response at sample time ``dt``:
    ``omega`` as given (1-D, finite), or without it ``n`` points (1 to 2^24) over
    ``[0, pi/dt)`` as ``scipy.signal.freqz`` spaces them."""
    if omega is None:
        n = as_int("n", n, minimum=1, maximum=1 << 24)
        return np.arange(n) * (math.pi / dt / n)
    return as_1d("omega", omega)


DT_MIN: float = _core.DT_MIN
DT_MAX: float = _core.DT_MAX
"""Sample times accepted (seconds): a femtosecond to 30 years. Outside, the
frequency grids (pi/dt) overflow or lose every digit: not a sample time."""


def as_dt(name: str, dt) -> float:
    """A sample time: a finite float in [DT_MIN, DT_MAX] seconds (checked by the
    core, as model files are)."""
    v = as_float(name, dt)
    try:
        return _core.check_sample_time(v)
    except ParameterError as exc:
        raise ParameterError(
            f"{name}: expected a sample time between {DT_MIN:g} and {DT_MAX:g} s, got {v:g}"
        ) from exc


def same_dt(name: str, dt: float, ref: float, ref_name: str = "the plant") -> None:
    """Raise unless two sample times agree to 1e-9 (relative)."""
    if not math.isclose(dt, ref, rel_tol=1e-9, abs_tol=0.0):
        a, b = apart(dt, ref)
        raise ParameterError(
            f"{name}: sample time dt = {a} s differs from {ref_name}'s dt = {b} s; "
            "expected the same sample time"
        )


UNIT_KEYS = ("input_units", "output_units")
"""The unit fields of a model file's meta block."""


def as_units(units) -> dict[str, str] | None:
    """The ``units`` argument (a controller's, a design's) as the meta block's
    unit fields: a dict with ``input_units`` and/or ``output_units``, strings."""
    if units is None:
        return None
    if not isinstance(units, dict):
        raise ParameterError(
            f"units: expected a dict with 'input_units' and/or 'output_units', got {units!r}"
        )
    unknown = sorted(set(units) - set(UNIT_KEYS))
    if unknown:
        raise ParameterError(
            f"units: unknown key(s) {unknown}; expected 'input_units' (the command's) "
            "and 'output_units' (the reference's and the measurement's)"
        )
    out = {}
    for k in UNIT_KEYS:
        v = units.get(k)
        if v is None:
            continue
        if not isinstance(v, str):
            raise ParameterError(f"units: {k}: expected a string, got {v!r}")
        out[k] = v
    return out or None


def returned(name: str, y, shape: tuple[int, ...], what: str) -> np.ndarray:
    """What a user's callback ``name`` returned, as finite real numbers of
    ``shape`` (``what`` says what each is, for the message); anything else
    raises :class:`ParameterError` naming the callback."""
    if np.iscomplexobj(y):  # a cast would drop the imaginary part with only a warning
        raise ParameterError(f"{name} returned complex values; expected real numbers")
    try:
        a = np.asarray(y, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ParameterError(
            f"{name} returned something that is not an array of numbers ({exc})"
        ) from None
    if a.shape != shape:
        raise ParameterError(f"{name} returned shape {a.shape}; expected {shape}, {what}")
    if not np.isfinite(a).all():
        i = np.unravel_index(int(np.flatnonzero(~np.isfinite(a))[0]), a.shape)
        at = i[0] if len(i) == 1 else i
        raise ParameterError(f"{name} returned a non-finite value ({a[i]}) at sample {at}")
    return a


def trial_output(name: str, y, n: int, trial: int, partial) -> np.ndarray:
    """What a learning trial's callback ``name`` returned, as ``n`` finite real
    samples (:func:`returned`); anything else raises
    :class:`~hystcomp.TrialError` naming the trial, with ``partial()`` (the
    trials completed before) as its ``result``."""
    try:
        return returned(name, y, (n,), "one output sample per input sample")
    except ParameterError as exc:
        raise TrialError(f"trial {trial}: {exc}", trial=trial, result=partial()) from None
