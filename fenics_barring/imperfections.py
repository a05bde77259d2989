"""Imperfections of the rolls as inputs: geometry, lower-cylinder motion, forced response (docs/model.md,
"Roundness and imperfections").

A mesh of identical sectors is round: it forces only the harmonics k M of the rotation
frequency. Physical forcing is then stated in the case's ``[imperfection]`` table
(:class:`fenics_barring.config.Imperfection`, re-exported here) and enters the model in two
places, both pure numpy functions of this module:

* :func:`reference_geometry`: the stress-free reference positions X' of the cover's nodes in
  the body frame, with the out-of-roundness harmonics and the core run-out. The solver maps
  the mesh geometry through it *before* it builds the operators and the lumped masses, so the
  imperfect cover is stress-free by construction and everything downstream (tied nodes
  x = R(θ) X' + (0, y_c), the tied moment Σ m X', the rotation's initial velocity) uses X'.
  :func:`nominal_geometry` is its inverse (the drawings magnify the imperfection with the motion).
* :func:`lower_centre`: the lab centre of the lower cylinder at the roll angle θ, its
  eccentricity turning with it at ω R_u / R_l; :func:`touching_drop` lowers it so that the
  imperfect rolls just touch at t = 0 (no initial penetration).

Conventions (one set, used throughout): lab frame x right, y up; the upper roll turns
counter-clockwise by θ(t) = ∫ω dt about the origin (its rotation axis) and a body point X
is at x = R(θ) X in the lab; polar angles φ are measured from +x, counter-clockwise, in the
body frame about the cover's own axis; the nip is at the bottom, lab angle -π/2, i.e. body
angle -π/2 - θ. The lower cylinder turns the other way, by θ_l = -θ R_u / R_l (rolling
speed matched at the nip). SI units: m, rad, s, kg, N.

First-order nip picture (:func:`nip_interference`, :func:`forced_response`): each imperfection
adds a geometric approach δ_imp(θ) at the nip, the core on its spring and the nip stiffness
responds to k_nip δ_imp. These are the analytic references for the forced response of the
validation (docs/model.md, "Checks" V10: a stated imperfection gives a response linear in its amplitude).
"""

from __future__ import annotations

import math

import numpy as np

from fenics_barring.config import IMPERFECTION_TAPERS, Imperfection

__all__ = ["Imperfection", "IMPERFECTION_TAPERS", "harmonic_sum", "outer_radius_profile", "taper_weight",
           "runout_offset", "reference_geometry", "nominal_geometry", "lower_angle", "lower_centre", "touching_drop",
           "nip_interference", "interference_harmonics", "nip_transfer", "runout_response", "forced_response"]


# --- the cover's stress-free geometry -------------------------------------------------------------


def harmonic_sum(phi, harmonics) -> np.ndarray:
    """Σ a_n cos(n φ + φ_n) (m) at body angles ``phi`` (rad, any shape) for ``harmonics`` [(n, a_n, φ_n), ...]."""
    phi = np.asarray(phi, dtype=float)
    out = np.zeros_like(phi)
    for n, a, phase in harmonics:
        out += a * np.cos(n * phi + phase)
    return out


def outer_radius_profile(phi, imperfection: Imperfection, outer_radius: float) -> np.ndarray:
    """Stress-free outer radius r(φ) = R + Σ a_n cos(nφ + φ_n) (m) about the cover's own axis (docs/model.md,
    "Roundness and imperfections")."""
    return outer_radius + harmonic_sum(phi, imperfection.cover_harmonics)


def taper_weight(r, taper: str, inner_radius: float, outer_radius: float) -> np.ndarray:
    """Through-thickness weight w(r) of the out-of-roundness: the radial shift is w(r) Σ a_n cos(nφ + φ_n).

    ``"linear"``: w = (r - r_i)/(R - r_i), clipped to [0, 1], so exactly 0 on (and inside) the
    bonded inner edge and exactly 1 on the outer surface (and beyond it, for nodes one ulp
    outside). ``"none"``: w = 1 everywhere: the whole section, the core's surface included, is
    out of round and the cover's thickness is uniform.

    Raises:
        ValueError: for an unknown ``taper``.
    """
    r = np.asarray(r, dtype=float)
    if taper == "linear":
        return np.clip((r - inner_radius) / (outer_radius - inner_radius), 0.0, 1.0)
    if taper == "none":
        return np.ones_like(r)
    raise ValueError(f"taper = {taper!r} must be one of {', '.join(map(repr, IMPERFECTION_TAPERS))}")


def runout_offset(imperfection: Imperfection) -> np.ndarray:
    """Body-frame position (m) of the cover's axis: e (cos φ_e, sin φ_e), shape (2,)."""
    e, phase = imperfection.runout, imperfection.runout_phase
    return np.array([e * math.cos(phase), e * math.sin(phase)])


def _positions_copy(X, name: str) -> np.ndarray:
    """A float copy of the (n, 2) or (n, 3) positions ``X`` (m); ValueError naming ``name`` for another shape."""
    X = np.asarray(X, dtype=float)
    if X.ndim != 2 or X.shape[1] not in (2, 3):
        raise ValueError(f"{name} must have shape (n, 2) or (n, 3), got {X.shape}")
    return X.copy()


def reference_geometry(X, imperfection: Imperfection, inner_radius: float, outer_radius: float) -> np.ndarray:
    """Stress-free body-frame reference positions X' of the imperfect cover (docs/model.md, "Roundness and
    imperfections").

    Two steps, in this order:

    1. out-of-roundness: each node moves radially about the cover's own axis (the origin of
       the nominal mesh), r' = r + w(r) Σ a_n cos(nφ + φ_n) at unchanged φ = atan2(y, x), with
       w the ``taper`` (:func:`taper_weight`); a node on the outer circle lands on
       r(φ) = R + Σ a_n cos(nφ + φ_n), a node on the bonded edge stays (linear taper);
    2. core run-out: every node, the bonded inner edge included, shifts rigidly by
       e (cos φ_e, sin φ_e) (:func:`runout_offset`).

    The out-of-roundness comes first because it is a property of the cover alone, stated
    about the cover's own axis (where the harmonics are measured, e.g. on a lathe), while
    the run-out is how that cover is mounted: after the shift the cover's axis sits e from
    the rotation axis (the origin), so the rotation R(θ) makes it orbit at radius e, and the
    tied inner edge turns about a point e away from its centre. In the other order the
    harmonics would be measured about the rotation axis, and an n = 1 harmonic and the
    run-out would mix. The two orders differ by O(a e / R) anyway.

    Not done here: the core's own mass stays balanced (its centre of mass on the rotation
    axis; run-out is geometric), while the cover's mass, shifted with its nodes, carries its
    unbalance m_cover e ω² (≈ 1.3 N at 5 µm, 146 rad/s, 12.3 kg), which the solver models as
    it stands. The map keeps every element's orientation for Σ|a_n| < 0.1 thickness (its
    Jacobian is 1 + Σ a_n cos(...)/thickness > 0.9 for the linear taper), but large n a_n / R
    shears the elements; n is meaningful only while the mesh resolves 2πR/n.

    Args:
        X: (n, 2) or (n, 3) nominal reference node positions in the body frame (m), the cover
            centred on the origin (e.g. ``mesh.geometry.x``; a third column is copied as is).
        imperfection: the case's :class:`Imperfection`.
        inner_radius, outer_radius: nominal radii r_i and R of the cover (m).

    Returns:
        A new array like ``X`` with the imperfect positions X' (m); ``X`` is not modified. The
        map is pointwise (each node from its own coordinates, the same float operations for
        every node), so ghost nodes map bitwise like their owners on every rank and any node
        order gives the same positions. A perfect roll returns an exact copy of ``X``.
    """
    out = _positions_copy(X, "X")
    if imperfection.is_perfect:
        return out
    xy = out[:, :2]
    if any(a != 0.0 for _, a, _ in imperfection.cover_harmonics):
        r = np.hypot(xy[:, 0], xy[:, 1])
        phi = np.arctan2(xy[:, 1], xy[:, 0])
        dr = taper_weight(r, imperfection.taper, inner_radius, outer_radius) * harmonic_sum(
            phi, imperfection.cover_harmonics)
        xy *= ((r + dr) / r)[:, None]
    xy += runout_offset(imperfection)
    return out


def nominal_geometry(X_ref, imperfection: Imperfection, inner_radius: float, outer_radius: float) -> np.ndarray:
    """The nominal (round) positions X of the imperfect reference positions X' (m): the inverse
    of :func:`reference_geometry`, for drawings that magnify the imperfection with the motion.

    Undoes the run-out shift, then the radial map at unchanged φ: r' = r + w(r) A(φ) with
    A = Σ a_n cos(nφ + φ_n) gives r = r' - A for ``taper = "none"`` and, for ``"linear"``
    (w = (r - r_i)/(R - r_i) inside the cover), r = (r' + r_i A/(R - r_i)) / (1 + A/(R - r_i)),
    which keeps the bonded edge (r' = r_i) fixed. Nodes of the linear taper outside [r_i, R]
    (round-off beyond the edges) are inverted with w clipped to 0 or 1, as they were mapped.
    Exact up to round-off (a few ulp of R).

    Args:
        X_ref: (n, 2) or (n, 3) imperfect body-frame positions (m); a third column is copied.
        imperfection, inner_radius, outer_radius: as for :func:`reference_geometry`.

    Returns:
        A new array like ``X_ref`` with the nominal positions; ``X_ref`` is not modified.
    """
    out = _positions_copy(X_ref, "X_ref")
    if imperfection.is_perfect:
        return out
    xy = out[:, :2]
    xy -= runout_offset(imperfection)
    if any(a != 0.0 for _, a, _ in imperfection.cover_harmonics):
        r1 = np.hypot(xy[:, 0], xy[:, 1])
        A = harmonic_sum(np.arctan2(xy[:, 1], xy[:, 0]), imperfection.cover_harmonics)
        if imperfection.taper == "linear":
            h = outer_radius - inner_radius
            r = (r1 + inner_radius * A / h) / (1.0 + A / h)
            r = np.where(r < inner_radius, r1, np.where(r > outer_radius, r1 - A, r))  # w clipped to 0 / 1
        else:
            r = r1 - A
        xy *= (r / r1)[:, None]
    return out


# --- the lower cylinder -------------------------------------------------------------------------


def lower_angle(theta, upper_radius: float, lower_radius: float, speed_ratio: float = 1.0):
    """Rotation angle of the lower cylinder θ_l = -θ s R_u / R_l (rad) when the upper roll has turned by θ.

    s = ``mating_roll.speed_ratio``, the mating roll's surface speed over the upper roll's (1: no slip).
    """
    return -np.asarray(theta, dtype=float) * (upper_radius / lower_radius * speed_ratio)


def lower_centre(theta, imperfection: Imperfection, upper_radius: float, lower_radius: float, drop: float = 0.0,
                 speed_ratio: float = 1.0):
    """Lab position (m) of the lower cylinder's (geometric) centre when the upper roll has turned by θ.

    c(θ) = (0, -(R_u + R_l) - drop) + e_l (cos(φ_l + θ_l), sin(φ_l + θ_l)),  θ_l = -θ s R_u / R_l:
    the lower cylinder turns about its axis, fixed at (0, -(R_u + R_l) - drop) (the nominal
    centre of :func:`fenics_barring.contact.lower_centre`, lowered by ``drop``), and its
    eccentricity vector turns with it at its own speed ω s R_u / R_l, clockwise (``lower_phase`` is its lab
    angle at θ = 0). Vectorised: ``theta`` may be an array (e.g. the θ of a block of steps),
    and then cx, cy are arrays of its shape; a scalar θ gives floats. With no eccentricity
    the centre is the constant nominal one.

    In the time loop the prediction x^{n+1} is checked against the cylinder at t^{n+1}:
    pass θ^{n+1}. The contact stays frictionless, so the lower cylinder's rotation acts only
    through this moving centre; the work its motion does on the cover is the contact work
    EPW the solver books (f_c · v̄ Δt of the cover's nodes).

    Args:
        theta: the upper roll's rotation angle(s) θ(t) (rad), :meth:`RotationSchedule.theta`.
        imperfection: the case's :class:`Imperfection` (``lower_eccentricity``, ``lower_phase``).
        upper_radius, lower_radius: nominal R_u (the cover's outer radius) and R_l (m).
        drop: lowering of the lower cylinder's axis (m, >= 0), :func:`touching_drop`.
        speed_ratio: s, the mating roll's surface speed over the upper roll's (:func:`lower_angle`).

    Returns:
        (cx, cy), m.
    """
    theta_arr = np.asarray(theta, dtype=float)
    angle = imperfection.lower_phase + lower_angle(theta_arr, upper_radius, lower_radius, speed_ratio)
    e = imperfection.lower_eccentricity
    cx = e * np.cos(angle)
    cy = -(upper_radius + lower_radius) - drop + e * np.sin(angle)
    if theta_arr.ndim == 0:
        return float(cx), float(cy)
    return cx, cy


def touching_drop(x_outer, centre, lower_radius: float) -> float:
    """How far (m, >= 0) to lower the lower cylinder so that no point of ``x_outer`` is inside it.

    With imperfections the nominal centre (0, -(R_u + R_l)), where a round roll touches the
    lower cylinder in one point at t = 0 (docs/model.md, "Contact"), can put the imperfect outer surface
    inside it (run-out or a harmonic pointing down, the eccentricity pointing up), and the
    kinematic contact would kick those nodes out in one step (≈ 10 m/s for 5 µm). Lowering
    the lower cylinder's axis by d = max_i (sqrt(R_l² - q_x,i²) - q_y,i), q_i = x_i - c, the
    exact vertical distance that brings the deepest node onto the circle, removes that:
    the rolls then just touch. Points beside the circle (|q_x| >= R_l) or already outside it
    give no drop; 0 if nothing penetrates (a perfect roll gives 0 or a round-off-sized
    value, ≲ 1e-16 m).

    Args:
        x_outer: (n, 2) lab positions of the outer-surface nodes at t = 0 (m): the cover's
            X' (θ = 0, y_c = 0).
        centre: (2,) lab centre of the lower cylinder at θ = 0 with drop = 0, from
            :func:`lower_centre`.
        lower_radius: R_l (m).

    Returns:
        d (m). Under MPI each rank holds some of the outer nodes: reduce with MPI.MAX, then
        pass the result as ``drop`` to :func:`lower_centre` for the whole run.
    """
    q = np.asarray(x_outer, dtype=float)[:, :2] - np.asarray(centre, dtype=float)[:2]
    beside = np.abs(q[:, 0]) < lower_radius
    if not np.any(beside):
        return 0.0
    q = q[beside]
    d = np.sqrt(lower_radius**2 - q[:, 0] ** 2) - q[:, 1]
    return max(0.0, float(d.max()))


# --- the nip: first-order interference and the forced response of the core ------------------------


def nip_interference(theta, imperfection: Imperfection, upper_radius: float, lower_radius: float,
                     speed_ratio: float = 1.0):
    """Geometric approach at the nip that the imperfections add, to first order in their amplitudes (m).

    δ_imp(θ) = -e sin(θ + φ_e) + Σ a_n cos(nθ + nπ/2 - φ_n) + e_l sin(φ_l - θ s R_u/R_l),

    positive when the surfaces overlap more (the nip is compressed more, the core pushed up):

    * run-out: the cover's axis is at lab e (cos(θ + φ_e), sin(θ + φ_e)); its bottom moves
      down by -e sin(θ + φ_e);
    * out-of-roundness: the outer surface at the nip, body angle -π/2 - θ, sticks out by
      Σ a_n cos(n(-π/2 - θ) + φ_n);
    * lower eccentricity: the lower cylinder's centre is e_l sin(φ_l + θ_l) above its axis, turning at
      the mating roll's own speed (s = ``speed_ratio``, :func:`lower_angle`).

    Neglected: O(e²/R, a e/R) cross terms and the change of curvature at the nip (relative
    error ≈ (n a_n)² / (2 a_n R (1 + R/R_l)), 4e-4 for n = 9, a_n = 3 µm). The nip averages
    the surface over its width 2a (6-7.5 mm, docs/model.md, "Reference values"), so the harmonics' term holds for
    wavelengths 2πR/n ≫ 2a only (n ≪ 190 on the paper's roll). Vectorised over ``theta``.
    """
    theta = np.asarray(theta, dtype=float)
    rho = upper_radius / lower_radius * speed_ratio
    delta = -imperfection.runout * np.sin(theta + imperfection.runout_phase)
    for n, a, phase in imperfection.cover_harmonics:
        delta = delta + a * np.cos(n * theta + n * math.pi / 2.0 - phase)
    delta = delta + imperfection.lower_eccentricity * np.sin(imperfection.lower_phase - rho * theta)
    return float(delta) if delta.ndim == 0 else delta


def interference_harmonics(imperfection: Imperfection, upper_radius: float,
                           lower_radius: float, speed_ratio: float = 1.0) -> list[tuple[float, complex]]:
    """:func:`nip_interference` as harmonics of the roll angle: [(ν, D_ν), ...], δ_imp(θ) = Re Σ D_ν e^{iνθ}.

    Run-out: ν = 1, D = i e e^{iφ_e}; harmonic n: ν = n, D = a_n e^{i(nπ/2 - φ_n)}; lower
    eccentricity: ν = s R_u/R_l (s = ``speed_ratio``), D = i e_l e^{-iφ_l}. Zero amplitudes are left out; equal ν
    are not merged. At constant ω each one is a forcing at ν ω (rad/s).
    """
    out = []
    if imperfection.runout != 0.0:
        out.append((1.0, 1j * imperfection.runout * np.exp(1j * imperfection.runout_phase)))
    for n, a, phase in imperfection.cover_harmonics:
        if a != 0.0:
            out.append((float(n), a * np.exp(1j * (n * math.pi / 2.0 - phase))))
    if imperfection.lower_eccentricity != 0.0:
        out.append((upper_radius / lower_radius * speed_ratio,
                    1j * imperfection.lower_eccentricity * np.exp(-1j * imperfection.lower_phase)))
    return out


def nip_transfer(frequency: float, m: float, k_spring: float, c: float, k_nip: float) -> complex:
    """Core displacement per unit nip interference at angular frequency Ω (rad/s): k_nip / (k + k_nip - mΩ² + icΩ).

    The single-DOF model of :func:`runout_response`, for a forcing k_nip D e^{iΩt}.
    """
    return k_nip / (k_spring + k_nip - m * frequency**2 + 1j * c * frequency)


def runout_response(e: float, omega: float, m: float, k_spring: float, c: float, k_nip: float,
                    phase: float = 0.0) -> complex:
    """Steady forced vertical response of the nipped core to a core run-out e at the rotation frequency.

    Model: the core with the cover as one vertical DOF y (m, positive up, measured from the
    static equilibrium under the load), on the support spring k and dashpot c, in series
    with the nip stiffness k_nip linearised about the working load. The nip force on the
    core is k_nip (δ_static - y + δ_imp), δ_imp the extra approach the run-out makes
    (:func:`nip_interference`): the cover's axis is at lab e (cos(θ + φ_e), sin(θ + φ_e)),
    so the cover's bottom point sits at y - R + e sin(θ + φ_e) and δ_imp = -e sin(θ + φ_e).
    The static parts cancel, leaving

        m ÿ + c ẏ + (k + k_nip) y = k_nip δ_imp(θ) = -k_nip e sin(ωt + φ_e) = Re[i k_nip e e^{iφ_e} e^{iωt}]

    at constant ω (θ = ωt + const: φ_e then includes the constant). With y = Re[Y e^{iωt}],

        Y = i k_nip e e^{iφ_e} / (k + k_nip - m ω² + i c ω),

    i.e. y(t) = |Y| cos(ωt + arg Y). Well below resonance (f_r = 23 Hz ≪ f_n ≈ 210 Hz) the
    core follows the run-out quasi-statically, Y ≈ k_nip/(k + k_nip) · i e e^{iφ_e} (≈ 0.95 of
    the run-out with the paper's values): it rises when the eccentric cover's bottom points
    down. At resonance |Y| = k_nip e / (c ω_n).

    Where the numbers come from (one consistent set: full width, kg, N/m, N s/m, or all per
    unit width, as the solver's Case.core_per_width; Y does not change):

    * k_nip: the tangent nip stiffness from the static FE nip solve,
      ``fenics_barring.nip.nip_result(case).stiffness`` (N/m, full width, at the working
      load ``case.load.force``, spring excluded, placement-averaged, elastic at E0). At
      f_r the Prony terms with τ ≲ 1/ω are relaxed and the cover is softer:
      ``nip_result(case, E=...)`` with a relaxed modulus bounds that effect (docs/model.md, "Reference values": 0.84 E0
      gives 76.0 µm instead of 67.4 µm at 50 kN).
    * m: ``nip_result(case).mass`` (the vertical mode's modal mass, core plus the cover's
      participating mass, kg) or ``case.core.total_mass``; k = ``case.core.stiffness``;
      c = ``case.core.damping``.

    Not included: the cover's own viscoelastic damping in the nip, which near resonance
    dominates c (84 N s/m) and bounds the response, so this is an upper bound there; the
    cover's mass unbalance m_cover e ω² (≈ 1.3 N at 5 µm, negligible next to k_nip e ≈ 5 kN).

    Args:
        e: run-out (m, ``imperfection.runout``).
        omega: rotation speed ω (rad/s), constant.
        m, k_spring, c, k_nip: as above.
        phase: φ_e (rad, ``imperfection.runout_phase``).

    Returns:
        The complex amplitude Y (m).
    """
    return 1j * e * np.exp(1j * phase) * nip_transfer(omega, m, k_spring, c, k_nip)


def forced_response(imperfection: Imperfection, omega: float, m: float, k_spring: float, c: float, k_nip: float,
                    upper_radius: float, lower_radius: float) -> list[tuple[float, complex]]:
    """Steady forced core response to all the imperfections at constant ω: [(ν, Y_ν), ...].

    y(t) = Re Σ Y_ν e^{iνθ(t)}, Y_ν = D_ν k_nip / (k + k_nip - m (νω)² + i c νω), with (ν, D_ν)
    from :func:`interference_harmonics` and the single-DOF model of :func:`runout_response`
    (same inputs, same limits); the run-out's entry equals :func:`runout_response`. Linear
    in each amplitude.
    """
    return [(nu, D * nip_transfer(nu * omega, m, k_spring, c, k_nip))
            for nu, D in interference_harmonics(imperfection, upper_radius, lower_radius)]
