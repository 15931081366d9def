"""Signal conditioning used by the criteria: low-pass filter and sliding means over distance.

EN 14363:2016 (and UIC 518) evaluate wheel-rail forces after a 20 Hz low-pass filter;
Y/Q and the track-shift force ΣY are further smoothed by a 2 m sliding mean over the
distance run (UIC 518 / EN 14363 tables of assessment quantities: "(ΣY)2m, (Y/Q)2m:
filter ≥ 20 Hz, sliding mean 2 m, sampling interval 0.5 m"). The standard fixes the
cut-off, not the filter family; we use a 4th-order Butterworth applied forward and
backward (zero phase, effective order 8), so peaks are not shifted in time.
"""

from __future__ import annotations

import numpy as np
from scipy import signal as _signal

from .errors import AssessmentError

#: Default low-pass cut-off for wheel-rail forces [Hz] (EN 14363:2016, UIC 518).
FORCE_CUTOFF = 20.0
#: Default Butterworth order (applied twice by the zero-phase filter).
FILTER_ORDER = 4


def _as_1d(values, name: str) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.ndim != 1:
        raise AssessmentError(f"{name}: expected a 1-D array, got shape {arr.shape}")
    return arr


def lowpass(values, sample_rate: float, cutoff: float = FORCE_CUTOFF, order: int = FILTER_ORDER) -> np.ndarray:
    """Zero-phase Butterworth low-pass filter along the last axis.

    Parameters
    ----------
    values : array_like
        Signal(s) [any unit], time along the last axis, uniformly sampled.
    sample_rate : float
        Sampling rate [Hz].
    cutoff : float
        -3 dB cut-off of one pass [Hz]; default 20 Hz (EN 14363:2016 for Y, Q, Y/Q, ΣY).
        ``cutoff >= sample_rate / 2`` returns the signal unchanged (nothing to remove).
    order : int
        Butterworth order of one pass.

    Returns
    -------
    numpy.ndarray
        The filtered signal, same shape.

    Notes
    -----
    ``scipy.signal.sosfiltfilt`` with a Butterworth design: magnitude response
    |H(f)|² = 1 / (1 + (f/f_c)^{2n})² (two passes), zero phase. The record is extended at
    both ends by its mirror image over about three cut-off periods, so a sample at either end is
    filtered like one inside the record. Records shorter than the pad are filtered with a
    shortened pad.
    """
    arr = np.asarray(values, dtype=float)
    if not np.isfinite(sample_rate) or sample_rate <= 0:
        raise AssessmentError(f"lowpass: sample_rate must be > 0 Hz, got {sample_rate!r}")
    if not np.isfinite(cutoff) or cutoff <= 0:
        raise AssessmentError(f"lowpass: cutoff must be > 0 Hz, got {cutoff!r}")
    nyquist = 0.5 * sample_rate
    if cutoff >= nyquist or arr.shape[-1] < 2:
        return arr.copy()
    sos = _signal.butter(order, cutoff / nyquist, btype="low", output="sos")
    n = arr.shape[-1]
    # the pad covers the impulse response (about three periods of the cut-off); an even
    # (mirror) extension, because the odd one (scipy's default) makes the filtered signal pass
    # through the raw end sample exactly: a spike in the last sample would leave the "filtered"
    # record unattenuated and decide a criterion
    padlen = min(max(3 * (2 * len(sos) + 1), int(np.ceil(3.0 * sample_rate / cutoff))), n - 1)
    return _signal.sosfiltfilt(sos, arr, axis=-1, padlen=padlen, padtype="even")


def sliding_mean_over_distance(values, distance, window: float = 2.0) -> np.ndarray:
    """Centred sliding mean of a signal over the distance run.

    Parameters
    ----------
    values : array_like
        Signal samples y_i [any unit], shape (n,).
    distance : array_like
        Distance run (chainage) s_i at each sample [m], shape (n,), strictly increasing.
    window : float
        Window length L [m]; EN 14363 uses 2 m.

    Returns
    -------
    numpy.ndarray
        ȳ(s_i) = (1/L) ∫_{s_i-L/2}^{s_i+L/2} y ds (trapezoidal integration of the sampled
        signal, linear interpolation at the window ends), shape (n,). Samples whose
        window does not lie fully inside the record are NaN; if the whole record is
        shorter than L, every sample gets the mean over the whole record.

    Notes
    -----
    EN 14363:2016 / UIC 518: (ΣY)_2m and (Y/Q)_2m are 2 m sliding means. The standard
    steps the window by 0.5 m; evaluating it at every sample gives the same maximum or
    a slightly larger one (finer stepping), i.e. it is conservative.
    """
    y = _as_1d(values, "sliding_mean_over_distance: values")
    s = _as_1d(distance, "sliding_mean_over_distance: distance")
    if y.shape != s.shape:
        raise AssessmentError(
            f"sliding_mean_over_distance: values {y.shape} and distance {s.shape} differ in shape"
        )
    if not (np.isfinite(window) and window > 0):
        raise AssessmentError(f"sliding_mean_over_distance: window must be > 0 m, got {window!r}")
    if y.size == 0:
        return y.copy()
    if y.size == 1:
        return y.copy()
    if np.any(np.diff(s) <= 0):
        raise AssessmentError(
            "sliding_mean_over_distance: distance must be strictly increasing (the vehicle must move); "
            "a stationary run has no distance-based mean"
        )
    length = s[-1] - s[0]
    if length <= window:
        mean = np.trapezoid(y, s) / length
        return np.full_like(y, mean)
    cumulative = np.concatenate(([0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(s))))
    out = np.full_like(y, np.nan)
    inside = (s - 0.5 * window >= s[0]) & (s + 0.5 * window <= s[-1])
    lo = s[inside] - 0.5 * window
    hi = s[inside] + 0.5 * window
    out[inside] = (_integral_to(lo, s, y, cumulative) * -1 + _integral_to(hi, s, y, cumulative)) / window
    return out


def _integral_to(points: np.ndarray, s: np.ndarray, y: np.ndarray, cumulative: np.ndarray) -> np.ndarray:
    """∫_{s0}^{p} y ds for each p (piecewise-linear y)."""
    idx = np.clip(np.searchsorted(s, points, side="right") - 1, 0, s.size - 2)
    ds = points - s[idx]
    h = s[idx + 1] - s[idx]
    slope = (y[idx + 1] - y[idx]) / h
    return cumulative[idx] + y[idx] * ds + 0.5 * slope * ds * ds
