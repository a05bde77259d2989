"""Prescribed time histories: the core's rotation ω(t) and the vertical load F(t).

Pure functions of time in SI units (s, rad/s, rad/s², rad, N). Every function accepts a
scalar time (and returns a float) or a numpy array of times (and returns an array).
Times before 0 are rejected; after the last breakpoint a schedule stays constant.
"""

import numpy as np

#: Named rotation schedules of the paper: (times in s, ω in rad/s).
NAMED_SCHEDULES = {
    # Fig. 3: α = 20 rad/s² for 5 s, then 0.922 rad/s² up to 146.1 rad/s at 55 s.
    "paper-fig3": ((0.0, 5.0, 55.0), (0.0, 100.0, 146.1)),
    # Fig. 6: spin-up to the barring speed in 5 s, hold, stop in 1 s after 60 s.
    "paper-fig6": ((0.0, 5.0, 60.0, 61.0), (0.0, 146.1, 146.1, 0.0)),
}

#: Barring speed of the paper, rad/s (fr = 23.25 Hz, polygon number 9).
BARRING_OMEGA = 146.1


def _as_times(t):
    """Return ``t`` (s) as a float array and whether it was a scalar; reject t < 0."""
    arr = np.asarray(t, dtype=float)
    if np.any(arr < 0.0) or not np.all(np.isfinite(arr)):
        raise ValueError(f"time must be finite and >= 0, got {t!r}")
    return arr, arr.ndim == 0


def _result(values, scalar):
    return float(values) if scalar else values


class PiecewiseLinear:
    """A continuous piecewise-linear function of time, constant after its last breakpoint.

    Args:
        times: breakpoints in s, strictly increasing, the first one 0.
        values: function values at the breakpoints (same length as ``times``).

    A single breakpoint ``times = [0]`` gives a constant function.
    """

    def __init__(self, times, values):
        self.times = np.array(times, dtype=float).reshape(-1)
        self.values = np.array(values, dtype=float).reshape(-1)
        if self.times.size == 0 or self.times.size != self.values.size:
            raise ValueError(f"times and values must be non-empty and of equal length, "
                             f"got {self.times.size} and {self.values.size}")
        if self.times[0] != 0.0 or np.any(np.diff(self.times) <= 0.0):
            raise ValueError(f"times must start at 0 and increase strictly, got {self.times.tolist()}")
        if not np.all(np.isfinite(self.values)):
            raise ValueError(f"values must be finite, got {self.values.tolist()}")
        dt = np.diff(self.times)
        # Slope of each segment; the segment after the last breakpoint is flat.
        self._slopes = np.append(np.diff(self.values) / dt, 0.0)
        # Exact integral from 0 to each breakpoint (trapezoidal rule is exact here).
        self._integrals = np.concatenate(([0.0], np.cumsum(0.5 * (self.values[1:] + self.values[:-1]) * dt)))
        for arr in (self.times, self.values, self._slopes, self._integrals):
            arr.flags.writeable = False

    def _segment(self, t):
        """Index of the segment holding each time (right-continuous at breakpoints)."""
        return np.searchsorted(self.times, t, side="right") - 1

    def value(self, t):
        """Function value at time ``t`` (s)."""
        arr, scalar = _as_times(t)
        return _result(np.interp(arr, self.times, self.values), scalar)

    def slope(self, t):
        """Time derivative at ``t`` (s): piecewise constant, the right-hand slope at a breakpoint."""
        arr, scalar = _as_times(t)
        return _result(self._slopes[self._segment(arr)], scalar)

    def integral(self, t):
        """Exact integral of the function from 0 to ``t`` (s), quadratic on each segment."""
        arr, scalar = _as_times(t)
        i = self._segment(arr)
        s = arr - self.times[i]
        return _result(self._integrals[i] + self.values[i] * s + 0.5 * self._slopes[i] * s**2, scalar)


class RotationSchedule(PiecewiseLinear):
    """Prescribed rotation speed ω(t) of the core, rad/s, piecewise linear in time."""

    @classmethod
    def named(cls, name):
        """The paper's schedule ``name``, one of :data:`NAMED_SCHEDULES`."""
        if name not in NAMED_SCHEDULES:
            raise ValueError(f"unknown rotation schedule {name!r}; known: {', '.join(NAMED_SCHEDULES)}")
        return cls(*NAMED_SCHEDULES[name])

    @classmethod
    def constant(cls, omega=BARRING_OMEGA):
        """ω(t) = ``omega`` (rad/s) for all t >= 0, starting at full speed."""
        return cls([0.0], [omega])

    def omega(self, t):
        """Rotation speed ω at time ``t`` (s), rad/s."""
        return self.value(t)

    def alpha(self, t):
        """Angular acceleration α = dω/dt at time ``t`` (s), rad/s²."""
        return self.slope(t)

    def theta(self, t):
        """Rotation angle θ = ∫₀ᵗ ω dt at time ``t`` (s), rad, exact."""
        return self.integral(t)


def load(t, force, ramp_time):
    """Vertical load at time ``t`` (s): ``force`` (N) ramped linearly over ``ramp_time`` (s).

    F(t) = force · min(t / ramp_time, 1); ``ramp_time = 0`` applies the full force at once.
    """
    arr, scalar = _as_times(t)
    if ramp_time < 0.0:
        raise ValueError(f"ramp_time must be >= 0, got {ramp_time!r}")
    ramp = np.ones_like(arr) if ramp_time == 0.0 else np.minimum(arr / ramp_time, 1.0)
    return _result(force * ramp, scalar)
