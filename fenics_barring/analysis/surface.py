"""The cover's radial surface profiles u_r(s) in the body frame (SI units): harmonic content
(paper Fig. 8), the nip's position, the nip-wave fronts and their speeds (Fig. 7), the shift
between two profiles, and the core's rigid translation to subtract from them."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from fenics_barring.analysis.vibration import _line_fit


def _periodic_uniform(s: np.ndarray, u: np.ndarray, period: float, m: int) -> np.ndarray:
    """u(s) linearly interpolated (periodically) onto m uniform points 0, L/m, … ."""
    grid = np.arange(m) * (period / m)
    return np.interp(grid, s, u, period=period)


@dataclass(frozen=True)
class Harmonics:
    """Harmonic content of a periodic surface profile.

    ``orders`` n = 1…nmax (-), ``amplitudes`` (m) of u_r ≈ mean + Σ A_n cos(n s/R - φ_n),
    ``phases`` φ_n (rad), ``mean`` (m), ``dominant`` the n of the largest A_n (the number
    of humps of the pattern, Fig. 8), ``rms`` (m) of the profile about its mean.
    """

    orders: np.ndarray
    amplitudes: np.ndarray
    phases: np.ndarray
    mean: float
    dominant: int
    rms: float


def harmonic_content(s: np.ndarray, ur: np.ndarray, nmax: int = 30, circumference: float | None = None) -> Harmonics:
    """Harmonics n = 1…nmax of the radial surface displacement u_r(s) (m) around the roll.

    ``s`` (m) is the circumferential coordinate of the surface nodes (any order, need not
    be uniform) on [0, circumference), default circumference = the span of ``s`` plus one
    mean node spacing (i.e. 2πR for nodes covering the whole circle). The profile is
    interpolated periodically onto a uniform grid (≥ 8 nmax points, ≥ 2 × the node count),
    the mean removed and FFT'd; A_n = 2 |c_n|.

    Note: while the roll is nipped the nip indentation (tens of µm, narrow) spreads over all
    orders; use profiles after contact removal (Fig. 8) for the pattern's order.
    """
    u, c = _uniform_spectrum(s, ur, nmax, circumference)
    mean = float(c[0].real)
    n = np.arange(1, nmax + 1)
    amps = 2.0 * np.abs(c[1:nmax + 1])
    phases = -np.angle(c[1:nmax + 1])
    return Harmonics(orders=n, amplitudes=amps, phases=phases, mean=mean, dominant=int(n[np.argmax(amps)]),
                     rms=float(np.sqrt(np.mean((u - mean) ** 2))))


def _uniform_spectrum(s, ur, nmax: int, circumference: float | None):
    """(u, c): u(s) interpolated periodically onto a uniform grid (≥ 8 nmax points, ≥ 2 × the
    node count) and its complex Fourier coefficients c_0…c_nmax, u ≈ c_0 + Σ 2 Re(c_n e^{i n 2π s/L})."""
    s = np.asarray(s, float)
    ur = np.asarray(ur, float)
    order = np.argsort(s)
    s, ur = s[order], ur[order]
    if circumference is None:
        circumference = _circumference(s)
    m = int(2 ** np.ceil(np.log2(max(8 * nmax, 2 * s.size))))
    u = _periodic_uniform(s, ur, circumference, m)
    return u, np.fft.rfft(u)[:nmax + 1] / m


def fourier_coefficient(s: np.ndarray, ur: np.ndarray, order: int, circumference: float | None = None) -> complex:
    """Complex Fourier coefficient c_n (m) of the surface profile u_r(s) for n = ``order``.

    Convention: u_r ≈ mean + Σ_n 2 Re(c_n e^{i n φ}), φ = 2π s / circumference, so a profile
    A cos(n φ + φ_0) has c_n = (A/2) e^{i φ_0}; same grid as :func:`harmonic_content`.
    """
    return complex(_uniform_spectrum(s, ur, int(order), circumference)[1][int(order)])


def nip_body_coordinate(theta, outer_radius: float, circumference: float | None = None):
    """Body-frame circumferential coordinate (m) of the nip for the core rotation θ (rad).

    Convention (assumed for ``profiles.h5``): s = R · (atan2(Y, X) mod 2π), the polar angle
    of the reference position, counter-clockwise; θ counter-clockwise; the nip at the
    bottom of the roll (lab angle -π/2). Then s_nip = R ((-π/2 - θ) mod 2π), which moves at
    ds/dt = -ωR in the body frame.
    """
    L = 2.0 * np.pi * outer_radius if circumference is None else circumference
    return np.mod(outer_radius * (-0.5 * np.pi - np.asarray(theta, float)), L)


def nip_position(s: np.ndarray, ur: np.ndarray, circumference: float | None = None) -> float:
    """Body-frame position (m) of the nip: the minimum of u_r(s) (largest compression, m).

    Refined by a parabola through the three nodes around the minimum (periodic).
    """
    s = np.asarray(s, float)
    ur = np.asarray(ur, float)
    L = float(circumference) if circumference is not None else _circumference(s)
    k = int(np.argmin(ur))
    km, kp = (k - 1) % s.size, (k + 1) % s.size
    sm = s[k] - np.mod(s[k] - s[km], L)
    sp = s[k] + np.mod(s[kp] - s[k], L)
    x = np.array([sm, s[k], sp])
    yv = ur[[km, k, kp]]
    den = (x[0] - x[1]) * (x[0] - x[2]) * (x[1] - x[2])
    a = (x[2] * (yv[1] - yv[0]) + x[1] * (yv[0] - yv[2]) + x[0] * (yv[2] - yv[1])) / den if den else 0.0
    if a > 0:
        b = (x[2] ** 2 * (yv[0] - yv[1]) + x[1] ** 2 * (yv[2] - yv[0]) + x[0] ** 2 * (yv[1] - yv[2])) / den
        xv = -b / (2 * a)
        if sm <= xv <= sp:
            return float(np.mod(xv, L))
    return float(s[k])


def _circumference(s: np.ndarray) -> float:
    """2πR estimated from sorted nodal s covering the circle: last + one mean spacing."""
    s = np.sort(np.asarray(s, float))
    return float(s[-1] + (s[-1] - s[0]) / max(s.size - 1, 1))


def core_translation_radial(s: np.ndarray, theta, y, outer_radius: float) -> np.ndarray:
    """Radial component (m) at the surface points s (m) of the core's vertical translation y (m).

    The body-frame displacement of the core is R(θ)ᵀ(0, y) (docs/model.md, "Kinematics"), whose radial component
    at the body-frame angle φ = s/R is y sin(φ + θ) (-y at the nip φ = -π/2 - θ). A
    profile u_r(s) of body-frame displacements contains it as an n = 1 harmonic (a core
    15 µm down shows as ±15 µm around the roll); subtract it to see the cover's own
    deformation. ``theta`` (rad) and ``y`` scalars, or arrays (n_p,) giving (n_p, n_nodes).
    """
    phi = np.asarray(s, float) / outer_radius
    th = np.asarray(theta, float)
    yy = np.asarray(y, float)
    if th.ndim == 0 and yy.ndim == 0:
        return float(yy) * np.sin(phi + float(th))
    return yy.reshape(-1, 1) * np.sin(phi[None, :] + th.reshape(-1, 1))


def local_baseline(s: np.ndarray, ur: np.ndarray, width: float = 0.04,
                   circumference: float | None = None) -> np.ndarray:
    """Moving median (m) of u_r over ``width`` (m) of circumference, periodic, at the nodes s (m).

    Follows the slowly varying shape of a profile (barring pattern, centrifugal growth,
    core translation) but not narrow features such as the nip (~6 mm) or a wave front, so
    |u_r - local_baseline| isolates those.
    """
    from scipy.ndimage import median_filter
    s = np.asarray(s, float)
    L = float(circumference) if circumference is not None else _circumference(s)
    m = int(2 ** np.ceil(np.log2(max(512, 2 * s.size))))
    grid = np.arange(m) * (L / m)
    order = np.argsort(s)
    u = np.interp(grid, s[order], np.asarray(ur, float)[order], period=L)
    size = max(3, int(round(width / (L / m))) | 1)
    med = median_filter(u, size=size, mode="wrap")
    return np.interp(s, grid, med, period=L)


def front_distance(s: np.ndarray, ur: np.ndarray, origin: float, direction: int, circumference: float,
                   exclude: float = 0.0, max_distance: float | None = None, threshold: float | None = None,
                   rel_threshold: float = 0.3, baseline="median", baseline_width: float = 0.04,
                   detached: bool = False) -> float:
    """Distance (m) from ``origin`` (m) along ``direction`` (+1: increasing s) to a wave front.

    The front is the farthest point within (``exclude``, ``max_distance``] (m, default
    circumference/2) where the disturbance |u_r - baseline| exceeds ``threshold`` (m;
    default ``rel_threshold`` × the largest disturbance in that range), i.e. the first
    exceedance met when scanning from far ahead (undisturbed material) back towards the
    origin, refined by linear interpolation of the crossing. NaN if nothing exceeds the
    threshold.

    ``baseline``: ``"median"`` (of the whole profile: for a flat profile), ``"local"``
    (:func:`local_baseline` over ``baseline_width`` m: for a profile with a pattern or a
    core translation in it), a reference profile on the same nodes (e.g. an earlier one),
    or a constant (m).

    ``detached``: accept a front only if the disturbance drops below the threshold
    somewhere between ``exclude`` and it, i.e. it is not just the tail of the nip's own
    deformation reaching past ``exclude`` (NaN otherwise).
    """
    s = np.asarray(s, float)
    ur = np.asarray(ur, float)
    if direction not in (1, -1):
        raise ValueError("direction must be +1 or -1")
    if baseline is None:
        baseline = "median"
    if isinstance(baseline, str):
        if baseline == "median":
            base = np.median(ur)
        elif baseline == "local":
            base = local_baseline(s, ur, baseline_width, circumference)
        else:
            raise ValueError(f"baseline = {baseline!r} must be 'median', 'local', a profile or a number")
    else:
        base = baseline
    dev = np.abs(ur - base)
    dist = np.mod(direction * (s - origin), circumference)
    lim = 0.5 * circumference if max_distance is None else max_distance
    order = np.argsort(dist)
    dist, dev = dist[order], dev[order]
    zone = (dist > exclude) & (dist <= lim)
    if not zone.any():
        return float("nan")
    thr = rel_threshold * dev[zone].max() if threshold is None else threshold
    hit = np.flatnonzero(zone & (dev > thr))
    if hit.size == 0 or not thr > 0:
        return float("nan")
    k = hit[-1]
    if detached:
        between = np.flatnonzero(zone[:k])
        if between.size == 0 or np.all(dev[between] > thr):
            return float("nan")
    if k + 1 < dist.size and dist[k + 1] <= lim and dev[k] != dev[k + 1]:
        frac = (dev[k] - thr) / (dev[k] - dev[k + 1])
        return float(dist[k] + frac * (dist[k + 1] - dist[k]))
    return float(dist[k])


@dataclass(frozen=True)
class FrontFit:
    """Speed of a nip-wave front fitted over successive body-frame profiles.

    ``direction`` (+1: towards increasing s). ``speed_material`` (m/s): the front's speed
    relative to the cover material (= its speed in the body frame, measured along
    ``direction``); this is what compares with the dilatational wave speed c_d.
    ``speed_rel_nip`` (m/s): d(distance from the nip)/dt. ``nip_speed`` (m/s): the nip's
    body-frame velocity ds/dt (≈ -ωR) used to convert one to the other:
    speed_material = speed_rel_nip + direction × nip_speed. ``stderr`` (m/s) and ``r2`` of
    the linear fit of the distance; ``t`` (s), ``distance`` (m) and ``nip`` (m) per profile.
    """

    direction: int
    speed_material: float
    speed_rel_nip: float
    nip_speed: float
    stderr: float
    r2: float
    t: np.ndarray
    distance: np.ndarray
    nip: np.ndarray

    def to_dict(self) -> dict:
        return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in dataclasses.asdict(self).items()}


def front_speed(t: np.ndarray, s: np.ndarray, ur: np.ndarray, direction: int = 1, nip="auto",
                omega=None, outer_radius: float | None = None, circumference: float | None = None,
                exclude: float = 0.01, max_distance: float | None = None, threshold: float | None = None,
                rel_threshold: float = 0.3, baseline="median", baseline_width: float = 0.04) -> FrontFit:
    """Fit the speed (m/s) of the wave front leaving the nip in ``direction`` (Fig. 7).

    Args:
        t: profile times (n_p,), s. s: body-frame surface coordinate (n_nodes,), m.
        ur: radial surface displacement (n_p, n_nodes), m.
        nip: ``"auto"`` (the minimum of each profile, :func:`nip_position`: only once the
            core's translation is subtracted, :func:`core_translation_radial`), an array of
            body-frame nip positions (n_p,) (m, e.g. :func:`nip_body_coordinate`), or a
            fixed float origin (m) for a source at rest in the material.
        omega, outer_radius: if both given (rad/s, m; omega scalar or (n_p,)), the nip's
            body-frame velocity is taken as -ωR instead of fitting the nip positions.
        exclude: distance (m) from the nip ignored (the nip and its extrusion bumps).
        max_distance, threshold, rel_threshold, baseline_width: see :func:`front_distance`.
        baseline: as :func:`front_distance` (``"median"``, ``"local"``, one profile or a
            constant, or an (n_p, n_nodes) array of per-profile baselines), or
            ``"previous"``: each profile minus the one before (the first is skipped),
            which cancels everything at rest in the body frame (pattern, centrifugal
            growth) and leaves what moved, the newest front position leading.

    The profiles are in the body frame, where the material is at rest and the nip moves at
    -ωR: the distance d_k of the front from the nip is tracked in each profile and fitted
    linearly, d = d0 + v_rel t; the front's speed relative to the material is then
    v_rel + direction × v_nip (see :class:`FrontFit`). Profiles where no front is found are
    skipped; at least 3 are needed.
    """
    t = np.asarray(t, float)
    s = np.asarray(s, float)
    ur = np.atleast_2d(np.asarray(ur, float))
    L = float(circumference) if circumference is not None else (
        2.0 * np.pi * outer_radius if outer_radius is not None else _circumference(s))
    if isinstance(nip, str):
        if nip != "auto":
            raise ValueError("nip must be 'auto', an array of positions or a float")
        nips = np.array([nip_position(s, row, L) for row in ur])
        moving = True
    elif np.ndim(nip) == 0:
        nips = np.full(t.size, float(nip))
        moving = False
    else:
        nips = np.asarray(nip, float)
        moving = True
    if isinstance(baseline, str) and baseline == "previous":
        base = [None] + [ur[k - 1] for k in range(1, t.size)]
    elif isinstance(baseline, str) or np.ndim(baseline) <= 1:
        base = [baseline] * t.size
    else:
        base = list(np.asarray(baseline, float))
    dist = np.array([front_distance(s, ur[k], nips[k], direction, L, exclude, max_distance, threshold,
                                    rel_threshold, base[k], baseline_width) if base[k] is not None else np.nan
                     for k in range(t.size)])
    ok = np.isfinite(dist)
    if ok.sum() < 3:
        raise ValueError(f"a front was found in only {int(ok.sum())} of {t.size} profiles (need 3)")
    _, v_rel, se, r2 = _line_fit(t[ok], dist[ok])
    if not moving:
        v_nip = 0.0
    elif omega is not None and outer_radius is not None:
        v_nip = float(-np.mean(np.asarray(omega, float)) * outer_radius)
    else:
        unwrapped = np.unwrap(nips, period=L)
        v_nip = float(np.polyfit(t - t[0], unwrapped, 1)[0]) if t.size >= 2 else 0.0
    return FrontFit(direction=direction, speed_material=float(v_rel + direction * v_nip), speed_rel_nip=float(v_rel),
                    nip_speed=v_nip, stderr=se, r2=r2, t=t[ok], distance=dist[ok], nip=nips[ok])


def profile_shift(s: np.ndarray, u1: np.ndarray, u2: np.ndarray, circumference: float | None = None) -> float:
    """Shift (m) that best maps profile u1(s) onto u2(s) on the circle (u2(s) ≈ u1(s - shift)).

    Periodic cross-correlation on a uniform grid (means removed) with parabolic peak
    refinement; the result is in (-L/2, L/2]. E.g. the drift of the barring pattern
    relative to the material between two times, or a wave's advance between two profiles
    when nothing else moves.
    """
    s = np.asarray(s, float)
    L = float(circumference) if circumference is not None else _circumference(s)
    order = np.argsort(s)
    s = s[order]
    m = int(2 ** np.ceil(np.log2(max(256, 4 * s.size))))
    a = _periodic_uniform(s, np.asarray(u1, float)[order], L, m)
    b = _periodic_uniform(s, np.asarray(u2, float)[order], L, m)
    a, b = a - a.mean(), b - b.mean()
    xc = np.fft.irfft(np.conj(np.fft.rfft(a)) * np.fft.rfft(b), m)
    k = int(np.argmax(xc))
    ym, y0, yp = xc[(k - 1) % m], xc[k], xc[(k + 1) % m]
    den = ym - 2 * y0 + yp
    frac = 0.5 * (ym - yp) / den if den != 0 else 0.0
    shift = (k + frac) * L / m
    return float((shift + 0.5 * L) % L - 0.5 * L)
