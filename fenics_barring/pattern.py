"""The body-frame polygonal pattern of a nipped, rolling cover, and how it evolves.

Barring leaves an N-hump pattern on the cover (paper Fig. 8): a deformation fixed in the
body frame, kept by the slow terms of the cover's memory. While the roll is nipped every
body-frame surface profile u_r(φ) (``profiles.h5``) also holds the nip's indentation,
tens of µm deep and carried round the body at -ω; its own n-th harmonic is of the order of
a µm, so a single profile cannot show a pattern of a fraction of that. Profiles taken at
different nip positions can: in the n-th complex Fourier coefficient of profile k,

    c_k = P(t_k) + Q e^{-i n φ_k},   φ_k = -π/2 - θ_k   (the body angle of the nip),

the pattern P is fixed in the body and the nip field (coefficient Q in coordinates that
travel with the nip) turns with the nip. Over a window of profiles whose nip phases n φ_k
are spread, least squares separates them (P linear in time within the window, Q constant).
After the contact is removed Q = 0 and P is the Fourier coefficient itself.

The pattern P is what the cover carries in the body frame at that moment: the memory's
imprint plus the body-locked modulation of the nip field by a vibration at n f_r (both
turn with the body); the profiles after lifting the nip separate the two.

Conventions: u_r ≈ mean + Σ 2 Re(c_n e^{i n φ}) (:func:`fenics_barring.analysis.fourier_coefficient`),
φ the body-frame polar angle (rad, counter-clockwise), so a pattern A cos(n φ + φ_0) has
P = (A/2) e^{i φ_0}; amplitudes A = 2|P| in m; times in s; θ the roll angle (rad).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fenics_barring import analysis


@dataclass(frozen=True)
class PatternHistory:
    """The order-``order`` body-frame pattern per window of profiles.

    ``t`` (m,) mean time of each window (s); ``coefficient`` (m,) complex P (m); ``rate``
    (m,) complex dP/dt within the window (m/s); ``nip`` (m,) complex Q (m) of the nip field;
    ``residual`` (m,) rms misfit of the window's coefficients (m); ``count`` (m,) profiles
    per window; ``nipped`` (m,) whether the window's profiles were taken in contact.
    """

    order: int
    t: np.ndarray
    coefficient: np.ndarray
    rate: np.ndarray
    nip: np.ndarray
    residual: np.ndarray
    count: np.ndarray
    nipped: np.ndarray

    @property
    def amplitude(self) -> np.ndarray:
        """Pattern amplitude A = 2|P| (m)."""
        return 2.0 * np.abs(self.coefficient)

    def along(self, phase: float) -> np.ndarray:
        """Signed amplitude (m) of the pattern along A cos(n φ + phase): 2 Re(P e^{-i phase})."""
        return 2.0 * np.real(self.coefficient * np.exp(-1j * phase))


def nip_angle(theta) -> np.ndarray:
    """Body-frame polar angle (rad) of the nip for the roll angle θ (rad): (-π/2 - θ) mod 2π."""
    return analysis.nip_body_coordinate(theta, 1.0)


def coefficients(s: np.ndarray, ur: np.ndarray, order: int, circumference: float) -> np.ndarray:
    """(k,) complex n-th Fourier coefficients (m) of the profiles ``ur`` (k, n_nodes) at ``s`` (m)."""
    return np.array([analysis.fourier_coefficient(s, row, order, circumference) for row in np.atleast_2d(ur)])


def separate(t: np.ndarray, theta: np.ndarray, c: np.ndarray, order: int) -> tuple[complex, complex, complex, float]:
    """Least-squares (P, dP/dt, Q, rms residual) of c_k = P + dP/dt (t_k - t̄) + Q e^{-i n φ_k}.

    ``t`` (s), ``theta`` (rad) and ``c`` (m) of k ≥ 4 profiles; raises ValueError when their nip
    phases n φ_k do not separate P from Q (all nearly equal: the design matrix is singular).
    """
    t = np.asarray(t, float)
    c = np.asarray(c, complex)
    if t.size < 4:
        raise ValueError(f"separating a pattern from the nip needs at least 4 profiles, got {t.size}")
    A = np.column_stack([np.ones(t.size), t - t.mean(), np.exp(-1j * order * nip_angle(theta))])
    if np.linalg.cond(A) > 1e3:
        raise ValueError("the profiles' nip phases n φ_k are too close to separate the pattern from the nip")
    x, *_ = np.linalg.lstsq(A, c, rcond=None)
    res = c - A @ x
    return complex(x[0]), complex(x[1]), complex(x[2]), float(np.sqrt(np.mean(np.abs(res) ** 2)))


def pattern_history(t, theta, s, ur, order: int, nipped, window: float, circumference: float) -> PatternHistory:
    """The body-frame pattern of order n from a run's profiles (module docstring).

    Args:
        t, theta: (k,) profile times (s) and roll angles (rad).
        s, ur: (n_nodes,) body-frame circumferential coordinates (m), (k, n_nodes) radial
            displacements relative to the core (m).
        order: the pattern's number of humps n.
        nipped: (k,) bool, profile taken in contact.
        window: length (s) of the consecutive, non-overlapping windows of nipped profiles;
            windows with fewer than 4 profiles or inseparable phases are left out.
        circumference: 2πR (m).

    Nipped windows give P by :func:`separate`; every profile out of contact is its own window
    (P = its coefficient, Q = 0, rate NaN).
    """
    t = np.asarray(t, float)
    theta = np.asarray(theta, float)
    nipped = np.asarray(nipped, bool)
    c = coefficients(s, ur, order, circumference)
    rows = []
    idx = np.flatnonzero(nipped)
    if idx.size:
        edges = np.arange(t[idx[0]], t[idx[-1]] + window, window)
        bins = np.clip(np.searchsorted(edges, t[idx], side="right") - 1, 0, max(edges.size - 1, 0))
        for b in np.unique(bins):
            k = idx[bins == b]
            try:
                P, dP, Q, res = separate(t[k], theta[k], c[k], order)
            except ValueError:
                continue
            rows.append((float(t[k].mean()), P, dP, Q, res, k.size, True))
    for k in np.flatnonzero(~nipped):
        rows.append((float(t[k]), c[k], complex(np.nan, np.nan), 0j, 0.0, 1, False))
    rows.sort(key=lambda r: r[0])
    cols = list(zip(*rows)) if rows else [()] * 7
    return PatternHistory(order=int(order), t=np.array(cols[0], float), coefficient=np.array(cols[1], complex),
                          rate=np.array(cols[2], complex), nip=np.array(cols[3], complex),
                          residual=np.array(cols[4], float), count=np.array(cols[5], int),
                          nipped=np.array(cols[6], bool))
