"""Pure functions on the time series (SI units): frequencies, settled-load figures."""

from __future__ import annotations

import numpy as np


def dominant_frequency(t: np.ndarray, y: np.ndarray, fmin: float = 0.0, fmax: float = np.inf,
                       pad: int = 16) -> float:
    """Frequency (Hz) of the largest spectral peak of a uniformly sampled signal.

    The mean and linear trend are removed, a Hann window is applied, the FFT is zero-padded
    ``pad`` times and the peak is refined by a parabola through the log-magnitudes of the
    three bins around it. Only frequencies in [fmin, fmax] are searched.
    """
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    if t.size < 8:
        raise ValueError("dominant_frequency needs at least 8 samples")
    dt = float(np.mean(np.diff(t)))
    y = y - np.polyval(np.polyfit(t - t[0], y, 1), t - t[0])
    n = pad * t.size
    spec = np.abs(np.fft.rfft(y * np.hanning(t.size), n))
    freq = np.fft.rfftfreq(n, dt)
    band = (freq >= max(fmin, freq[1])) & (freq <= fmax)
    idx = np.flatnonzero(band)
    k = idx[np.argmax(spec[idx])]
    if 0 < k < spec.size - 1:
        a, b, c = np.log(spec[k - 1:k + 2] + 1e-300)
        shift = 0.5 * (a - c) / (a - 2 * b + c) if (a - 2 * b + c) != 0 else 0.0
        return float((k + shift) * (freq[1] - freq[0]))
    return float(freq[k])


def settled_window(case) -> tuple[float, float] | None:
    """(t_a, t_b) of the settled constant-load phase, or None if the case has none.

    t_b is the end time or the contact-removal time; the first quarter after the load
    ramp is left out so that the ramp's transient has decayed.
    """
    t_ramp = case.load.ramp_time
    t_b = case.end_time
    if case.contact.removal_time is not None:
        t_b = min(t_b, case.contact.removal_time)
    if not case.contact.enabled or case.load.force <= 0 or t_b <= 1.1 * t_ramp:
        return None
    return t_ramp + 0.25 * (t_b - t_ramp), t_b


def settled_load_summary(cols: dict, case) -> dict:
    """static_displacement_um, nip_half_width_mm and vertical_frequency_hz over the settled window.

    The static displacement is the mean downward core displacement (µm), the nip half-width
    the mean half-extent of the nodes in contact (mm), and the vertical frequency the
    dominant frequency of the core displacement in the window (FFT, Hz), given when the
    window holds at least 0.02 s.
    """
    win = settled_window(case)
    if win is None or cols["t"].size == 0:
        return {}
    sel = (cols["t"] >= win[0]) & (cols["t"] <= win[1])
    if sel.sum() < 8:
        return {}
    out = {"settled_window_s": [float(win[0]), float(win[1])],
           "static_displacement_um": float(-1e6 * np.mean(cols["y"][sel])),
           "nip_half_width_mm": float(1e3 * np.mean(cols["nip_half_width"][sel]))}
    if cols["t"][sel][-1] - cols["t"][sel][0] >= 0.02:
        out["vertical_frequency_hz"] = dominant_frequency(cols["t"][sel], cols["y"][sel], fmin=20.0)
    return out
