"""Two covered rolls in one nip (:class:`TwoCovers`): both covers' memories, each returning to the nip after its
own roll's revolution, and the two masses of the pair on their supports.

The nip is a chain of three nodes along the vertical (docs/predictor.md, "Two covered rolls"): the upper core
y_u, the contact interface ξ between the two covers (massless) and the mating roll's core y_l (m, perturbations
about the static nip). In the linearised model each cover is a linear, time-invariant element between its core
and the interface, with the dynamic stiffness of today's single-cover model (:class:`DelayModel`, the nip alone,
K(s) = D(s) − (M s² + c s + k)) at its own roll's speed:

    K_u(s): the upper cover, memory returning after T_u = 2π/ω;
    K_l(s): the mating cover, memory returning after T_l = 2π/ω_l, ω_l = s_r ω R_u/R_l
            (``mating_roll.speed_ratio`` s_r; T_l/T_u = R_l/(s_r R_u), the ratio of the diameters at s_r = 1).

The same contact force F passes through both (the interface has no mass), and the approaches add:
Y_l − Y_u = F/K_u + F/K_l. The two covers are therefore in series: their compliances add,
K_s = K_u K_l/(K_u + K_l) (N/m). With Z_u = M s² + c s + k, Z_l = m_l s² + c_l s + k_l the chain's
equations are Z_u Y_u + K_u (Y_u − Ξ) = 0, K_u (Ξ − Y_u) + K_l (Ξ − Y_l) = 0, Z_l Y_l + K_l (Y_l − Ξ) = 0,
and their determinant is

    G(s) = Z_u Z_l (K_u + K_l) + K_u K_l (Z_u + Z_l)        (sprung mating roll, (N/m)³),
    G(s) = Z_u (K_u + K_l) + K_u K_l                        (fixed mating roll: G/Z_l as Z_l → ∞, (N/m)²),

= (K_u + K_l) [Z_u Z_l + K_s (Z_u + Z_l)]: the pair's characteristic function of today's model with the series
stiffness K_s, times K_u + K_l. Its roots are the pair's and, where K_u and K_l vanish together, interface
modes that move ξ without loading either roll (the two covers' complementary imprints; they exist only for
covers whose K have a common zero, e.g. two identical covers at the same speed). Written with the entire
functions K̃ = K Π f (:meth:`SpeedKernel.E`, Π f = :meth:`SpeedKernel.pole_factor`), G Π_u f Π_l f =
Z_u Z_l (K̃_u Π_l f + K̃_l Π_u f) + K̃_u K̃_l (Z_u + Z_l) is entire where the single covers' E are
(:func:`chain_determinant`).

Roots by homotopy continuation in two stages, as in :meth:`DelayModel.roots`: the memory-free pair (both covers
relaxing in their passage, no memory of earlier revolutions: A_u, A_l for K_u, K_l), whose roots near the two
undamped modes of two masses joined by k_s = k_u k_l/(k_u + k_l) are named ``"core"``/``"mating"`` by
kinetic-energy share (:meth:`DelayModel.pair_modes`); then the upper cover's memory λ_u: 0 → 1 with the mating
cover memory-free (its poles not multiplied in), the upper memory roots starting at −1/τ + i N ω; then the
mating cover's λ_l: 0 → 1, its memory roots (``"mating memory tau=..."``) starting at −1/τ + i M ω_l. The
stages keep coinciding poles (identical covers at the same speed) from starting two roots at one point.

Static nip of the mating cover (:func:`mating_cover_case`): nip.py's static solve of the mating cover on its
own rigid core (its own mesh, geometry and instantaneous moduli) against a rigid circle of the upper roll's
radius; its k_n and kernel are the mating cover's. Both covers carry the same contact force F_c, and the upper
support spring carries k (δ_u + δ_l) of the load F: F = F_c + k (δ_u + δ_l) (+ the sprung mating roll's give,
nip.py). One fixed-point pass finds it: the upper cover's solve at F, the mating cover's at its F_c, which gives
δ_l, then the upper cover's at F − k δ_l and the mating cover's at the new F_c (a third solve would move F_c by
0.4 % and k_n by 0.12 % for the paper's cover on both rolls, R_l = 0.4 m, where the second moved them by 7 % and
2.5 %). Each
cover's nip is thus solved against a rigid counter-surface at the common force: a linearisation of the real
contact of two soft covers, whose common contact is wider than either's against a rigid circle.
Units: SI; forces and stiffnesses for the full width (N, N/m); s in 1/s.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from fenics_barring.predict.delay_model import DelayModel, Root, SpeedKernel
from fenics_barring.predict.roots import continuation, newton, unique_roots

#: kernels of the two-cover model: continuation needs the memory's poles (not the sketch's point delay)
TWO_COVER_KINDS = ("fe", "rect")


def series_stiffness(k_u, k_l):
    """The two covers in series, k_u k_l/(k_u + k_l) (N/m; complex dynamic stiffnesses alike): the compliances add."""
    return k_u * k_l / (k_u + k_l)


def contact_force(load: float, spring: float, deflection: float, mating_spring: float | None = None) -> float:
    """F_c (N) of a static nip: the load F less the support spring's share, F = F_c + k (δ + F_c/k_l) (nip.py;
    ``mating_spring`` None: a fixed mating roll, no give)."""
    series = 1.0 + spring / mating_spring if mating_spring else 1.0
    return (load - spring * deflection) / series


def chain_determinant(zu, zl, ku, kl, pu=1.0, pl=1.0):
    """G Π_u Π_l of the chain core–interface–core (module docstring): Z_u Z_l (K̃_u Π_l + K̃_l Π_u) + K̃_u K̃_l
    (Z_u + Z_l), or with ``zl`` None (fixed mating roll) Z_u (K̃_u Π_l + K̃_l Π_u) + K̃_u K̃_l; K̃ = K Π (N/m),
    Π the pole factors (-). With the moduli of every argument it is the sum of the moduli of its terms."""
    if zl is None:
        return zu * (ku * pl + kl * pu) + ku * kl
    return zu * zl * (ku * pl + kl * pu) + ku * kl * (zu + zl)


def rigid_mating_case(case, diameter_ratio: float | None = None):
    """``case`` with its mating roll's cover removed (the upper cover against a rigid circle), the mating roll's
    radius set to ``diameter_ratio`` R_u if given (m); the mating roll's support kept."""
    mr = dataclasses.replace(case.mating_roll, inner_radius=None, radius=None)
    geo = case.geometry
    if diameter_ratio is not None:
        geo = dataclasses.replace(geo, lower_radius=diameter_ratio * geo.outer_radius)
    return dataclasses.replace(case, geometry=geo, mating_roll=mr, mating_material=None, mating_mesh=None)


def mating_cover_ring(case, diameter_ratio: float | None = None) -> tuple[float, float]:
    """(R_l, thickness) (m) of the mating roll's cover: its radius (``diameter_ratio`` R_u if given, the cover's
    thickness kept) and thickness; a one-line :class:`CaseError` without a cover or for a ratio too small."""
    from fenics_barring.config import CaseError
    if not case.mating_roll.covered:
        raise CaseError("mating_roll.inner_radius is unset: the two-cover predictor needs a covered mating roll")
    geo = case.geometry
    thickness = geo.lower_radius - case.mating_roll.inner_radius
    if diameter_ratio is None:
        return geo.lower_radius, thickness
    radius = diameter_ratio * geo.outer_radius
    if not radius > thickness:
        raise CaseError(f"diameter ratio {diameter_ratio:g}: the mating roll's radius {radius:.4g} m must exceed its "
                        f"cover's thickness {thickness:.4g} m (ratio > {thickness / geo.outer_radius:.4g})")
    return radius, thickness


def mating_cover_case(case, force: float, diameter_ratio: float | None = None):
    """The mating cover as the upper roll of a case of its own, for nip.py's static solve: its ring
    (:func:`mating_cover_ring`), ``[mating_roll.material]`` and ``[mating_roll.mesh]``, on a rigid core without
    support (k = c = 0) against a rigid circle of the upper roll's radius R_u, loaded by the contact force
    ``force`` (N)."""
    from fenics_barring.config.sections import Core, Imperfection, Material, MatingRoll, MeshSpec
    radius, thickness = mating_cover_ring(case, diameter_ratio)
    ring = dataclasses.replace(case.geometry, outer_radius=radius, thickness=thickness,
                               lower_radius=case.geometry.outer_radius)
    mat = Material(**{f.name: getattr(case.mating_material, f.name) for f in dataclasses.fields(Material)})
    mesh = MeshSpec(**{f.name: getattr(case.mating_mesh, f.name) for f in dataclasses.fields(MeshSpec)})
    cover_mass = mat.density * ring.cover_area * ring.width
    return dataclasses.replace(rigid_mating_case(case), name=f"{case.name}-mating-cover", geometry=ring,
                               material=mat, mesh=mesh, core=Core(total_mass=2.0 * cover_mass, stiffness=0.0,
                                                                  damping=0.0),
                               load=dataclasses.replace(case.load, force=force), mating_roll=MatingRoll(),
                               imperfection=Imperfection())


def nip_only(model: DelayModel) -> DelayModel:
    """The cover's nip alone (no mass, support or mating roll): its D(s) is the dynamic stiffness K(s) (N/m)."""
    return dataclasses.replace(model, mass=0.0, damping=0.0, spring=0.0, mating=None)


@dataclass
class TwoCovers:
    """The pair of covered rolls (module docstring).

    Attributes:
        upper: the upper roll (mass M, support c, k, its cover's k_n and memory against a rigid circle of R_l) and in
            ``upper.mating`` the mating roll's support (m_l kg, c_l N s/m, k_l N/m), None for a fixed one.
        lower: the mating cover's nip alone (:func:`nip_only`): its k_n (N/m) and memory against a rigid circle of
            R_u, its kernel over its own angle.
        speed_ratio: ω_l/ω = s_r R_u/R_l (-): the mating roll's angular speed over the upper roll's.
    """

    upper: DelayModel
    lower: DelayModel
    speed_ratio: float

    #: the continuation steps of each stage (:attr:`DelayModel.LAMBDAS`)
    LAMBDAS = DelayModel.LAMBDAS
    #: roots closer than this share of their length scale are one (Newton stops at 1e-8): a memory root of the
    #: upper cover and one of the mating cover near the same pole can be only ~1e-7 of 1/τ apart (same τ and speed)
    DISTINCT = 3e-8

    @classmethod
    def from_case(cls, case, kind: str = "fe", placements: int = 16, use_cache: bool = True, cache_dir=None,
                  diameter_ratio: float | None = None) -> "TwoCovers":
        """The model of a case with a covered mating roll: the two static nips (nip.py, cached) and the covers'
        Prony series; ``diameter_ratio`` D_l/D_u replaces the mating roll's radius (cover thickness, mass and
        support kept)."""
        from fenics_barring import nip as nipmod
        if kind not in TWO_COVER_KINDS:
            raise ValueError(f"kind = {kind!r}: the two-cover predictor takes one of {TWO_COVER_KINDS}")
        mating_cover_ring(case, diameter_ratio)  # a cover, and room for it, before any solve
        mr = case.mating_roll
        rigid, delta_l = rigid_mating_case(case, diameter_ratio), 0.0
        for _ in range(2):  # the spring carries k (δ_u + δ_l): the upper cover's solve at F − k δ_l (module docstring)
            load = dataclasses.replace(case.load, force=case.load.force - case.core.stiffness * delta_l)
            upper_case = dataclasses.replace(rigid, load=load)
            nu = nipmod.nip_result(upper_case, placements=placements, use_cache=use_cache, directory=cache_dir)
            force = contact_force(nu.load, nu.spring, nu.static_deflection, mr.stiffness if mr.sprung else None)
            lower_case = mating_cover_case(case, force, diameter_ratio)
            nl = nipmod.nip_result(lower_case, placements=placements, use_cache=use_cache, directory=cache_dir)
            delta_l = nl.static_deflection
        r_l = lower_case.geometry.outer_radius
        return cls(DelayModel.from_nip(nu, upper_case, kind), nip_only(DelayModel.from_nip(nl, lower_case, kind)),
                   mr.speed_ratio * case.geometry.outer_radius / r_l)

    # -- the memory-free pair ------------------------------------------------------------------
    @property
    def k_series(self) -> float:
        """k_s = k_u k_l/(k_u + k_l) (N/m): the static nip of the two covers in series."""
        return series_stiffness(self.upper.k_n, self.lower.k_n)

    def pair_modes(self) -> list[tuple[complex, str]]:
        """The undamped modes [(i ω, "core" or "mating"), ...] (1/s) of the two masses on their supports joined
        by k_s (:meth:`DelayModel.pair_modes`); one "core" mode on a fixed mating roll."""
        m = dataclasses.replace(self.upper, k_n=self.k_series)
        if m.mating is None:
            return [(1j * math.sqrt((m.spring + m.k_n) / m.mass), "core")]
        return m.pair_modes()

    @property
    def natural_frequency(self) -> float:
        """The highest of :meth:`pair_modes` (Hz)."""
        return max(s.imag for s, _ in self.pair_modes()) / (2 * math.pi)

    # -- characteristic function ------------------------------------------------------------------
    def kernels(self, omega: float, sigma_min: float = -200.0, s_max: float | None = None):
        """(upper, mating) :class:`SpeedKernel` of the two covers' nips at ω and ω_l = speed_ratio ω (rad/s)."""
        if s_max is None:
            s_max = 4.0 * 2 * math.pi * self.natural_frequency + abs(sigma_min)
        return (SpeedKernel(nip_only(self.upper), omega, sigma_min, s_max),
                SpeedKernel(self.lower, self.speed_ratio * omega, sigma_min, s_max))

    def dynamic_stiffness(self, s, omega: float) -> tuple[np.ndarray, np.ndarray]:
        """(K_u, K_l)(s) (N/m): each cover's dynamic nip stiffness with its own memory, at ω and ω_l (rad/s)."""
        ku, kl = self.kernels(omega)
        return ku.D(s), kl.D(s)

    def characteristic(self, s, omega: float) -> np.ndarray:
        """G(s) (module docstring; (N/m)³ sprung, (N/m)² fixed) at the rates s (1/s) and the speed ω (rad/s)."""
        s = np.atleast_1d(np.asarray(s, complex))
        ku, kl = self.dynamic_stiffness(s, omega)
        zu, zl = self.upper.supports(s)
        return chain_determinant(zu, zl, ku, kl)

    def _stage(self, sku, skl, s, lam_u: float, lam_l: float | None, magnitude: bool = False):
        """G Π of a continuation stage: ``lam_l`` None: the upper memory at λ_u, the mating cover memory-free
        (A_l, its poles not multiplied in); else λ_u = 1 and the mating memory at ``lam_l``."""
        zu, zl = self.upper.supports(np.abs(s) if magnitude else s)  # M|s|² + c|s| + k: the moduli of Z's terms
        ku, pu = sku.E(s, lam_u, magnitude), sku.pole_factor(s)
        if lam_l is None:
            kl, pl = skl.A(s), np.ones(s.size, complex)
        else:
            kl, pl = skl.E(s, lam_l, magnitude), skl.pole_factor(s)
        if magnitude:
            zu, zl, kl, pu, pl = (None if x is None else np.abs(x) for x in (zu, zl, kl, pu, pl))
        return chain_determinant(zu, zl, ku, kl, pu, pl)

    # -- roots ---------------------------------------------------------------------------------
    def roots(self, omega: float, n_max: int | None = None, sigma_min: float = -200.0) -> list[Root]:
        """The roots in the bands N = round(Im s/ω) = 1 … n_max (default 1.6 ω_max/ω + 2, ω_max the higher
        pair mode) at the upper roll's speed ω (rad/s), Re s > ``sigma_min`` (1/s); origins ``"core"``,
        ``"mating"``, ``"memory tau=…"`` (the upper cover's) and ``"mating memory tau=…"``."""
        if not omega > 0:
            raise ValueError(f"omega = {omega!r} must be > 0 (rad/s)")
        wn = 2 * math.pi * self.natural_frequency
        if n_max is None:
            n_max = int(1.6 * wn / omega) + 2
        sku, skl = self.kernels(omega, sigma_min, s_max=(n_max + 1.5) * omega + abs(sigma_min))
        cap = 0.2 * omega
        starts, labels, taus, prony = [], [], [], []  # taus: each memory's decay time outside the nip, τ/β
        for s0, label in self.pair_modes():  # the memory-free pair: K̃ = A, no pole factors
            sc, okc = newton(lambda z: chain_determinant(*self.upper.supports(z), sku.A(z), skl.A(z)),
                             np.array([s0]), max_step=cap)
            if okc[0]:
                starts, labels, taus, prony = starts + [sc[0]], labels + [label], taus + [np.nan], prony + [np.nan]
        for tau, rate in zip(sku.slow_taus, sku.slow_rates):  # the poles −β/τ + i N ω
            N = np.arange(1, n_max + 1)
            starts, labels, taus = (starts + list(-rate + 1j * N * omega),
                                    labels + [f"memory tau={tau:g}"] * N.size, taus + [1.0 / rate] * N.size)
            prony += [tau] * N.size
        s, scl = self._follow(np.array(starts, complex), taus, cap, lambda lam: lambda z: self._stage(sku, skl, z,
                                                                                                        lam, None))
        wl = self.speed_ratio * omega
        for tau, rate in zip(skl.slow_taus, skl.slow_rates):
            M = np.arange(1, int((n_max + 0.5) * omega / wl) + 1)
            s = np.concatenate([s, -rate + 1j * M * wl])
            labels, taus = labels + [f"mating memory tau={tau:g}"] * M.size, taus + [1.0 / rate] * M.size
            prony += [tau] * M.size
        s, scl = self._follow(s, taus, cap, lambda lam: lambda z: self._stage(sku, skl, z, 1.0, lam))
        band = np.rint(s.imag / omega)
        with np.errstate(all="ignore"):
            resid = np.abs(self._stage(sku, skl, s, 1.0, 1.0)) / self._stage(sku, skl, s, 1.0, 1.0, magnitude=True)
        sel = np.isfinite(s) & (s.real > sigma_min) & (band >= 1) & (band <= n_max) & (resid < 1e-3)
        idx = np.flatnonzero(sel)
        z, keep = unique_roots(s[idx], list(idx), rtol=self.DISTINCT, scale=scl[idx])
        return [Root(complex(x), float(omega), labels[i], prony[i], float(taus[i])) for x, i in zip(z, keep)]

    def _follow(self, s, taus, cap, family):
        """The roots ``s`` continued through :attr:`LAMBDAS` of ``family`` (λ → function), with the length scale
        of each (min(1 + |s|, 1/τ) for a memory root); NaN where Newton fails at the last step."""
        scl = np.array([min(1.0 + abs(z), 1.0 / t) if np.isfinite(t) else 1.0 + abs(z) for z, t in zip(s, taus)])
        s, ok = continuation(family, s, scl, cap, self.LAMBDAS)
        return np.where(ok, s, np.nan), scl
