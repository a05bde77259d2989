"""The delay model of the nipped roll (:class:`DelayModel`, the module docstring of
:mod:`fenics_barring.predict`): its kernels, its characteristic function at one speed
(:class:`SpeedKernel`) and its roots (:class:`Root`), followed by homotopy continuation.

With a mating roll on its own support (``mating``: mass m_l, dashpot c_l, spring k_l) the nip joins two
bodies: with Z_u = M s² + c s + k, Z_l = m_l s² + c_l s + k_l and the nip's dynamic stiffness K_n(s) =
D(s) − Z_u (the cover's memory included, acting on the approach y_l − y_u), the pair's equations
Z_u Y_u + K_n (Y_u − Y_l) = 0, Z_l Y_l + K_n (Y_l − Y_u) = 0 have the characteristic function

    D_pair(s) = Z_u Z_l + K_n (Z_u + Z_l) = D(s) S(s) − Z_u(s)²,   S = Z_u + Z_l,

entire where D is; A, B and E_λ are multiplied by S the same way (E_pair = E S − Z_u² Π_slow f). Its
memory-free roots are the two coupled vertical modes, each followed as a root of its own: ``"core"``
(the upper roll carries more of the mode's kinetic energy, M Y_u² > m_l Y_l²) and ``"mating"`` (the mating
roll does; the two shares add up to 1, so the two modes get one name each). The mating
roll's rotation enters only the forcing (its eccentricity at ω_l), not the roots: it carries no cover.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from fenics_barring.predict.roots import continuation, newton, unique_roots


KINDS = ("fe", "rect", "sketch")


@dataclass
class Root:
    """One root s (1/s) of the characteristic equation at one speed ω (rad/s)."""

    s: complex
    omega: float
    origin: str  # "core", "memory tau=..." or "grid"
    tau: float = float("nan")  # the Prony term whose pole a memory root continues (s)
    decay_time: float = float("nan")  # τ/β, its imprint's own decay time outside the nip (s); NaN: τ

    @property
    def regeneration(self) -> float:
        """1 + τ_m Re s of a memory root (-), τ_m = τ/β the imprint's own decay time (:func:`retardation_factors`):
        the share of the memory's own decay 1/τ_m that the nip feeds back (> 1: the imprint grows); NaN for the
        core root."""
        t = self.decay_time if np.isfinite(self.decay_time) else self.tau
        return float(1.0 + t * self.s.real) if np.isfinite(t) else float("nan")

    @property
    def growth(self) -> float:
        """σ = Re s (1/s): > 0 grows."""
        return float(self.s.real)

    @property
    def frequency(self) -> float:
        """Im s / 2π (Hz)."""
        return float(self.s.imag / (2 * math.pi))

    @property
    def polygon(self) -> int:
        """N = round(Im s / ω): vibration periods per revolution."""
        return int(round(self.s.imag / self.omega))


@dataclass
class DelayModel:
    """The linear regenerative model of the nipped roll (module docstring).

    Attributes:
        mass: modal mass M (kg). damping: support dashpot c (N s/m). spring: support k (N/m).
        k_n: tangent nip stiffness, instantaneous moduli, spring excluded (N/m).
        taus: distinct Prony relaxation times (s).
        w: (len(taus), n) kernel w_τ(Δ) on Δ = j dpsi, j = 0…n−1 (N/m); zero beyond.
        dpsi: kernel grid step (rad).
        kind: ``"fe"``, ``"rect"`` or ``"sketch"``.
        rho_weights: (len(taus),) γ_τ of the sketch model (-).
        nip_width: contact width 2a (m), for the sketch model's nip time.
        radius: outer radius R (m).
        rho_fixed: a fixed ρ for the sketch model instead of ρ(ω) from the Prony series (-).
        mating: (m_l kg, c_l N s/m, k_l N/m) of a mating roll on its own support, full width; None: fixed.
        retardation: (len(taus),) β_τ (-): the memory of term τ decays at β_τ/τ outside the nip, where the cover
            is free of perturbation stress (its retardation rate), and at 1/τ in the nip; None: all ones.
    """

    mass: float
    damping: float
    spring: float
    k_n: float
    taus: np.ndarray = field(default_factory=lambda: np.zeros(0))
    w: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    dpsi: float = 1e-3
    kind: str = "fe"
    rho_weights: np.ndarray = field(default_factory=lambda: np.zeros(0))
    nip_width: float = 0.0
    radius: float = 0.21
    rho_fixed: float | None = None
    mating: tuple[float, float, float] | None = None
    retardation: np.ndarray | None = None

    # -- construction ---------------------------------------------------------------------
    @classmethod
    def from_nip(cls, nip, case, kind: str = "fe") -> "DelayModel":
        """The model of ``case`` (core damping, Prony series, the mating roll's support) on the static nip ``nip``
        (:class:`NipResult`)."""
        if kind not in KINDS:
            raise ValueError(f"kind = {kind!r} must be one of {KINDS}")
        from fenics_barring.material import Prony
        p = Prony.from_material(case.material)  # τ at the cover's temperature
        RG, RK = np.asarray(nip.kernel_shear), np.asarray(nip.kernel_bulk)
        fG = float(RG[0] / (RG[0] + RK[0]))
        taus = sorted(set(p.tau_g.tolist()) | set(p.tau_k.tolist()))
        gw = np.array([sum(g for g, t in zip(p.g, p.tau_g) if t == tau) for tau in taus])
        kw = np.array([sum(k for k, t in zip(p.k, p.tau_k) if t == tau) for tau in taus])
        dpsi = nip.kernel_dpsi
        if kind == "rect":
            width = nip.nip_width / case.geometry.outer_radius
            n = int(math.ceil(width / dpsi)) + 2
            tri = np.clip(1.0 - dpsi * np.arange(n) / width, 0.0, None) * nip.stiffness
            RG, RK = fG * tri, (1.0 - fG) * tri
        w = gw[:, None] * RG[None, :] + kw[:, None] * RK[None, :] if taus else np.zeros((0, RG.size))
        keep = (gw + kw) > 0
        beta = retardation_factors(np.asarray(taus, float), gw, kw, p.G0, p.K0) if taus else np.zeros(0)
        return cls(mass=nip.mass, damping=case.core.damping, spring=case.core.stiffness, k_n=nip.stiffness,
                   taus=np.asarray(taus, float)[keep], w=w[keep], dpsi=dpsi, kind=kind,
                   rho_weights=(gw * fG + kw * (1 - fG))[keep], nip_width=nip.nip_width,
                   radius=case.geometry.outer_radius, mating=_mating(case), retardation=beta[keep])

    @property
    def natural_frequency(self) -> float:
        """f_n = sqrt((k + k_n)/M) / 2π (Hz) of the elastic (instantaneous) nip; NaN without mass.
        With a mating roll: the higher of the pair's two (:meth:`pair_modes`)."""
        if not self.mass > 0:
            return float("nan")
        if self.mating is not None:
            return max(s.imag for s, _ in self.pair_modes()) / (2 * math.pi)
        return math.sqrt((self.spring + self.k_n) / self.mass) / (2 * math.pi)

    def pair_modes(self) -> list[tuple[complex, str]]:
        """The two undamped modes of the pair on the elastic nip k_n: [(i ω, "core" or "mating"), ...] (1/s),
        the label naming the body that carries more of the mode's kinetic energy (two masses, two supports,
        k_n between): "core" if M Y_u² > m_l Y_l², :meth:`upper_share`."""
        return [(1j * math.sqrt(w2), "core" if share > 0.5 else "mating") for w2, share in self._pair_shares()]

    def upper_share(self) -> list[float]:
        """The upper roll's share M Y_u² / (M Y_u² + m_l Y_l²) (-) of each pair mode's kinetic energy, lower mode
        first. The two modes' shares add up to 1 (the modes are M-orthogonal), so one is named "core" and the
        other "mating" unless both are exactly ½; a share between ⅓ and ⅔ is a coupled mode."""
        return [share for _, share in self._pair_shares()]

    def _pair_shares(self) -> list[tuple[float, float]]:
        """[(ω² (1/s²), the upper roll's kinetic-energy share), ...] of the two undamped pair modes, by ω²."""
        m_l, _, k_l = self.mating
        # symmetric form M^-½ K M^-½: orthonormal eigenvectors q, the amplitudes Y = M^-½ q, energy share q_u²
        ru, rl = 1.0 / math.sqrt(self.mass), 1.0 / math.sqrt(m_l)
        K = np.array([[(self.spring + self.k_n) * ru * ru, -self.k_n * ru * rl],
                      [-self.k_n * ru * rl, (k_l + self.k_n) * rl * rl]])
        w2, q = np.linalg.eigh(K)
        return [(float(w), float(q[0, i] ** 2)) for i, w in enumerate(w2)]

    def supports(self, s) -> tuple[np.ndarray, np.ndarray | None]:
        """(Z_u, Z_l) = (M s² + c s + k, m_l s² + c_l s + k_l) at s (1/s), N/m; Z_l None without a mating roll."""
        s = np.atleast_1d(np.asarray(s, complex))
        zu = self.mass * s**2 + self.damping * s + self.spring
        if self.mating is None:
            return zu, None
        m_l, c_l, k_l = self.mating
        return zu, m_l * s**2 + c_l * s + k_l

    def rho(self, omega: float) -> float:
        """ρ(ω) of the sketch model: the fraction of a nip indentation left after one revolution (-)."""
        if self.rho_fixed is not None:
            return float(self.rho_fixed)
        T = 2 * math.pi / omega
        tn = self.nip_width / (omega * self.radius)
        tau = self.taus
        return float(np.sum(self.rho_weights * -np.expm1(-tn / tau) * np.exp(-(T - tn) / tau)))

    # -- characteristic function ------------------------------------------------------------
    def speed(self, omega: float) -> "SpeedKernel":
        """The kernel's transforms at the speed ω (rad/s), for fast evaluation of D and E."""
        return SpeedKernel(self, omega)

    def characteristic(self, s, omega: float) -> np.ndarray:
        """D(s) (N/m) at the complex rates s (1/s) and the speed ω (rad/s)."""
        return self.speed(omega).D(s)

    def nip_stiffness(self, s, omega: float) -> np.ndarray:
        """Dynamic nip stiffness K_n(s) = D(s) − (M s² + c s + k) (N/m) (the nip alone, also with a mating roll)."""
        s = np.atleast_1d(np.asarray(s, complex))
        return self.speed(omega).D(s, single=True) - self.supports(s)[0]

    # -- roots ---------------------------------------------------------------------------------
    #: homotopy steps λ: 0 → 1 of E_λ = A Π f − λ (memory), continuing every root from λ = 0
    LAMBDAS = (0.02, 0.05, 0.1, 0.2, 0.3, 0.45, 0.6, 0.75, 0.9, 1.0)

    def roots(self, omega: float, n_max: int | None = None, sigma_min: float = -200.0, bands=None) -> list[Root]:
        """The roots in the bands N = 1 … n_max at the speed ω (rad/s) (default n_max: 1.6 ω_n/ω + 2).

        ``"fe"``/``"rect"``: homotopy continuation in λ of D_λ = A − λ B (A without the cover's
        memory of earlier revolutions, B that memory): the core root starts at the root of A
        near iω_n (with a mating roll: one root of A near each of the pair's modes, :meth:`pair_modes`),
        the memory roots of every term with β/τ < −``sigma_min`` start at its poles −β/τ + i N ω. ``"sketch"``: Newton from the core root and a grid in every band. Roots
        with Re s < ``sigma_min`` are dropped. ``bands``: only these N (the core root is always sought).
        """
        wn = 2 * math.pi * self.natural_frequency
        if n_max is None:
            if not math.isfinite(wn):
                raise ValueError("n_max is needed for a model without mass")
            n_max = int(1.6 * wn / omega) + 2
        sk = SpeedKernel(self, omega, sigma_min, s_max=(n_max + 1.5) * omega + abs(sigma_min))
        Ns = np.arange(1, n_max + 1) if bands is None else np.array(sorted(set(int(b) for b in bands)))
        cap = 0.2 * omega
        if self.mating is None:
            modes = [(-self.damping / (2 * self.mass) + 1j * wn, "core")] if self.mass > 0 else []
        else:
            modes = self.pair_modes()
        if self.kind == "sketch":
            starts, labels = [], []
            for s0, label in modes:
                starts += [s0]
                labels += [label]
            for sig in (-0.5 * abs(sigma_min), -0.1 * abs(sigma_min), -10.0, -1.0, 0.0, 5.0):
                for frac in (-0.3, 0.0, 0.3):
                    starts += list(sig + 1j * (Ns + frac) * omega)
                    labels += ["grid"] * Ns.size
            s, ok = newton(sk.D, np.array(starts, complex), max_step=cap)
            taus = decay = [np.nan] * len(labels)
        else:
            starts, labels, taus, decay = [], [], [], []
            for s0, label in modes:
                sc, okc = newton(lambda z: sk.A(z), np.array([s0]), max_step=cap)
                if okc[0]:
                    starts.append(sc[0])
                    labels.append(label)
                    taus.append(np.nan)
                    decay.append(np.nan)
            for tau, rate in zip(sk.slow_taus, sk.slow_rates):
                starts += list(-rate + 1j * Ns * omega)
                labels += [f"memory tau={tau:g}"] * Ns.size
                taus += [tau] * Ns.size
                decay += [1.0 / rate] * Ns.size
            s = np.array(starts, complex)
            # length scale of each root: β/τ near a memory pole (roots sit within a fraction of it)
            scl = np.array([min(1.0 + abs(z), t) if np.isfinite(t) else 1.0 + abs(z)
                            for z, t in zip(s, 1.0 / np.asarray(decay, float))])
            s, ok = continuation(lambda lam: lambda z: sk.E(z, lam), s, scl, cap, self.LAMBDAS)
        s, labels = s[ok], [lb for lb, k in zip(labels, ok) if k]
        taus, decay = [t for t, k in zip(taus, ok) if k], [t for t, k in zip(decay, ok) if k]
        if not self.kind == "sketch":
            scl = scl[ok]
        else:
            scl = 1.0 + np.abs(s)
        band = np.rint(s.imag / omega)
        sel = (s.real > sigma_min) & (band >= 1) & (band <= n_max)
        if s.size:  # relative residual: of D for the sketch, of E (whose terms cancel at a root) otherwise
            if self.kind == "sketch":
                scale = self.mass * np.abs(s) ** 2 + self.spring + self.k_n
                if self.mating is not None:
                    zu, zl = self.supports(s)
                    scale = scale * (np.abs(zu) + np.abs(zl)) + np.abs(zu) ** 2
                sel &= np.abs(sk.D(s)) / scale < 1e-6
            else:
                sel &= np.abs(sk.E(s)) / sk.E(s, magnitude=True) < 1e-3  # Im s carries ~1e-16 |s|
        s, labels, scl = s[sel], [lb for lb, k in zip(labels, sel) if k], scl[sel]
        taus, decay = [t for t, k in zip(taus, sel) if k], [t for t, k in zip(decay, sel) if k]
        s, keep = unique_roots(s, list(range(len(labels))), scale=scl)
        return [Root(complex(z), float(omega), labels[i], float(taus[i]), float(decay[i])) for z, i in zip(s, keep)]


class SpeedKernel:
    """The kernel's Laplace transforms at one speed ω (rad/s): D(s), A(s), E_λ(s) for complex arrays s.

    For each term τ, with b = (s + 1/τ)/ω = b0 + δ, δ = s/ω:
    near_τ(s) = (1/ωτ) ∫_0^Θ e^{−bθ} w_τ(θ) dθ (the nip passage itself), far_τ(s) =
    (1/ωτ) e^{−b(2π−Θ)} ∫_0^Θ e^{−bx} w_τ(Θ − x) dx e^{2π(1 − β_τ)/ωτ} (the arrival one revolution
    later, the memory having decayed at β_τ/τ between the passages, :func:`retardation_factors`) and
    f_τ = 1 − e^{−(s + β_τ/τ)T}; the integrals are power series in δ about b0 whose coefficients
    (moments of e^{−b0 θ} w_τ) are computed once per speed, so each evaluation is a polynomial.
    A = M s² + c s + k + k_n − Σ near_τ, B_τ = (near_τ (1 − f_τ) + far_τ)/f_τ, D = A − Σ B_τ,
    and E_λ = A Π_slow f − λ [Σ_slow (B_τ f_τ) Π_{slow≠τ} f + Σ_fast B_τ Π_slow f]: entire in the
    region Re s > σ_min where "slow" terms (β_τ/τ < −σ_min) have their poles −β_τ/τ + i m ω. With a mating roll each is the
    pair's (module docstring): A S − Z_u², D S − Z_u², E S − Z_u² Π_slow f, S = Z_u + Z_l.
    """

    #: terms of the power series in δ are ORDER_BASE + e |δ|_max Θ (|δ|_max = |s|_max/ω of the region)
    ORDER_BASE = 25
    #: refinement of the kernel grid for the moments
    REFINE = 16

    def __init__(self, model: DelayModel, omega: float, sigma_min: float = -200.0, s_max: float | None = None):
        self.m, self.omega = model, float(omega)
        self.kind = model.kind
        self.taus = np.asarray(model.taus, float)
        beta = np.ones(self.taus.size) if model.retardation is None else np.asarray(model.retardation, float)
        #: decay rate of each term's memory outside the nip, β/τ (1/s): its poles are −β/τ + i m ω
        self.pole_rates = beta / self.taus
        slow = self.pole_rates < -sigma_min if self.taus.size else np.zeros(0, bool)
        self.slow = slow
        self.slow_taus = self.taus[slow]
        self.slow_rates = self.pole_rates[slow]
        if self.kind == "sketch" or self.taus.size == 0:
            return
        n = model.w.shape[1]
        h = model.dpsi
        self.theta_end = h * (n - 1)
        fine = np.linspace(0.0, self.theta_end, (n - 1) * self.REFINE + 1)
        coarse = h * np.arange(n)
        wq = np.full(fine.size, 1.0)  # Simpson weights
        wq[1:-1:2], wq[2:-1:2] = 4.0, 2.0
        wq *= (fine[1] - fine[0]) / 3.0
        if s_max is None:
            s_max = 4.0 * 2 * math.pi * model.natural_frequency + abs(sigma_min)
        self.order = int(self.ORDER_BASE + math.e * (s_max / self.omega) * self.theta_end)
        k = np.arange(self.order)
        lf = np.array([math.lgamma(j + 1) for j in k])
        # θ^k / k! on the fine grid, by logs (θ = 0 handled by the k = 0 row)
        with np.errstate(divide="ignore", invalid="ignore"):
            logt = np.log(fine)
        with np.errstate(invalid="ignore"):
            pw = np.exp(k[:, None] * logt[None, :] - lf[:, None])
        pw[0] = 1.0
        pw[1:, 0] = 0.0
        sign = (-1.0) ** k
        self.cn = np.empty((self.taus.size, self.order))
        self.cf = np.empty((self.taus.size, self.order))
        self.b0 = 1.0 / (self.taus * self.omega)
        self.bo = self.pole_rates / self.omega  # decay per radian outside the nip
        for j, tau in enumerate(self.taus):
            wn = np.interp(fine, coarse, model.w[j])
            wf = np.interp(self.theta_end - fine, coarse, model.w[j])
            e = np.exp(-self.b0[j] * fine) * wq
            self.cn[j] = sign * (pw @ (e * wn)) / (self.omega * tau)
            self.cf[j] = sign * (pw @ (e * wf)) / (self.omega * tau)
        self.cnf = np.vstack([self.cn, self.cf])

    @staticmethod
    def _poly(c, x):
        """Σ_k c[:, k] x^k for every row of c (n, order) by Horner's rule; x complex (m,) → (n, m)."""
        out = np.zeros((c.shape[0], x.size), complex) + c[:, -1:]
        for k in range(c.shape[1] - 2, -1, -1):
            out *= x
            out += c[:, k:k + 1]
        return out

    def _terms(self, s):
        """(P + k_n, near (n_τ, m), far (n_τ, m), f (n_τ, m)).

        f_τ = −expm1(−2π b) is evaluated with the band's integer part of Im(s)/ω removed
        (e^{−2πi N} = 1 exactly), so that it keeps its relative accuracy next to the poles.
        """
        s = np.atleast_1d(np.asarray(s, complex))
        m = self.m
        P = m.mass * s**2 + m.damping * s + m.spring + m.k_n
        d = s / self.omega
        z = d - 1j * np.rint(d.imag)
        nt = self.taus.size
        both = self._poly(self.cnf, d)
        near, far = both[:nt], both[nt:]
        b = self.b0[:, None] + d[None, :]
        far *= np.exp(-b * (2 * math.pi - self.theta_end) + 2 * math.pi * (self.b0 - self.bo)[:, None])
        f = -np.expm1(-2 * math.pi * (self.bo[:, None] + z[None, :]))
        return P, near, far, f

    def pole_factor(self, s):
        """Π_slow f_τ(s) = Π_slow (1 − e^{−(s + β_τ/τ)T}) (-), the factor that makes E entire (ones without slow terms
        or for the sketch model, whose E is its D)."""
        s = np.atleast_1d(np.asarray(s, complex))
        if self.kind == "sketch" or not self.slow.any():
            return np.ones(s.size, complex)
        d = s / self.omega
        z = d - 1j * np.rint(d.imag)  # the band's integer part removed, as in _terms
        return np.prod(-np.expm1(-2 * math.pi * (self.bo[self.slow, None] + z[None, :])), axis=0)

    def _pair(self, s, value, factor=1.0):
        """``value`` of the roll on a fixed mating roll as the pair's: value S − Z_u² factor (unchanged without)."""
        zu, zl = self.m.supports(s)
        return value if zl is None else value * (zu + zl) - zu**2 * factor

    def A(self, s):
        """A(s) = M s² + c s + k + k_n − Σ near_τ: the roll on its nip, without the memory of past revolutions
        (the pair's with a mating roll)."""
        s = np.atleast_1d(np.asarray(s, complex))
        if self.kind == "sketch" or self.taus.size == 0:
            m = self.m
            return self._pair(s, m.mass * s**2 + m.damping * s + m.spring + m.k_n)
        P, near, _, _ = self._terms(s)
        return self._pair(s, P - near.sum(axis=0))

    def D(self, s, single: bool = False):
        """D(s) (N/m; the pair's, (N/m)², with a mating roll unless ``single``: the roll on a fixed one)."""
        s = np.atleast_1d(np.asarray(s, complex))
        m = self.m
        if self.kind == "sketch":
            P = m.mass * s**2 + m.damping * s + m.spring + m.k_n
            d = P - m.k_n * m.rho(self.omega) * np.exp(-s * 2 * math.pi / self.omega)
        elif self.taus.size == 0:
            d = m.mass * s**2 + m.damping * s + m.spring + m.k_n
        else:
            P, near, far, f = self._terms(s)
            d = P - near.sum(axis=0) - np.sum((near * (1 - f) + far) / f, axis=0)
        return d if single else self._pair(s, d)

    def E(self, s, lam: float = 1.0, magnitude: bool = False):
        """E_λ(s): D_λ = A − λ Σ B_τ times Π_slow f_τ (N/m); its roots are those of D_λ.

        ``magnitude=True`` returns the sum of the moduli of its terms instead (the scale of its round-off).
        """
        s = np.atleast_1d(np.asarray(s, complex))
        zu, zl = self.m.supports(s)
        if self.kind == "sketch" or self.taus.size == 0:
            if magnitude:
                m = self.m
                mag = m.mass * np.abs(s) ** 2 + m.damping * np.abs(s) + m.spring + m.k_n
                return mag if zl is None else mag * np.abs(zu + zl) + np.abs(zu) ** 2
            return self.D(s)
        P, near, far, f = self._terms(s)
        A = P - near.sum(axis=0)
        Bf = near * (1 - f) + far  # B_τ f_τ
        slow, fast = np.flatnonzero(self.slow), np.flatnonzero(~self.slow)
        fs = f[slow]
        prod = np.prod(fs, axis=0) if slow.size else np.ones(s.size, complex)
        first = (A - lam * np.sum(Bf[fast] / f[fast], axis=0)) * prod
        out, mag = first, np.abs(first)
        for i, j in enumerate(slow):
            others = np.prod(np.delete(fs, i, axis=0), axis=0) if slow.size > 1 else 1.0
            term = lam * Bf[j] * others
            out = out - term
            mag = mag + np.abs(term)
        if zl is not None:  # the pair's: E S − Z_u² Π_slow f
            out = out * (zu + zl) - zu**2 * prod
            mag = mag * np.abs(zu + zl) + np.abs(zu) ** 2 * np.abs(prod)
        return mag if magnitude else out


def retardation_factors(taus, g, k, G0: float, K0: float) -> np.ndarray:
    """β_τ (-): the rate at which the memory of each Prony term decays outside the nip, β_τ/τ, over its rate 1/τ
    at fixed strain.

    Outside the nip the perturbation leaves the thin cover (h ≪ the imprint's wavelength 2πR/N) free of radial
    and shear stress and laterally constrained: a column in uniaxial strain, whose modulus is the P-wave modulus
    K0 + 4G0/3 and whose Prony weight of term i is p_i = (k_i K0 + g_i 4G0/3)/(K0 + 4G0/3). At zero stress its
    strain is e = Σ p_i H_i and each internal variable H_i' = (e − H_i)/τ_i: the imprint recovers (creeps back)
    at the retardation rates, not at the relaxation rates 1/τ_i. With the terms' times well apart, the faster
    terms follow e (H_i = e) and the slower ones hold still while term j recovers:
    e (1 − P_j) = p_j H_j, P_j = Σ_{τ_i < τ_j} p_i, so H_j' = −β_j H_j/τ_j with

        β_j = 1 − p_j/(1 − P_j)   (the relaxed modulus after term j over the one before it).

    One term: β = 1 − p exactly (the standard linear solid's τ/τ_retardation = E∞/E0). ``taus`` (s), ``g``,
    ``k`` (-) per distinct τ; returns (len(taus),).
    """
    taus, g, k = (np.asarray(x, float) for x in (taus, g, k))
    M = K0 + 4.0 * G0 / 3.0
    p = (k * K0 + g * 4.0 * G0 / 3.0) / M
    order = np.argsort(taus)
    faster = np.empty_like(p)
    faster[order] = np.concatenate([[0.0], np.cumsum(p[order])[:-1]])
    return 1.0 - p / (1.0 - faster)


def _mating(case) -> tuple[float, float, float] | None:
    """(m_l kg, c_l N s/m, k_l N/m) of the case's sprung mating roll, full width; None for a fixed one."""
    mr = case.mating_roll
    return (mr.mass, mr.damping or 0.0, mr.stiffness) if mr.sprung else None
