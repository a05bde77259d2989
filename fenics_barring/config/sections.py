"""The tables of a case file, one frozen dataclass per TOML table and one field per key (SI units).

Each table checks its own values when it is built (:class:`~fenics_barring.config.values._Section`);
:data:`SECTIONS` maps the table names to the dataclasses. The checks that span tables (the mesh
sizes and the imperfection against the cover thickness, the core's mass against the cover's) are
:class:`~fenics_barring.config.case.Case`'s.
"""

import dataclasses
import math
from dataclasses import dataclass
from typing import ClassVar

from fenics_barring import kinematics, schedule
from fenics_barring.material import dilatational_speed, shift_factor
from fenics_barring.config.values import CaseError, _coerce, _fmt, _non_negative, _one_of, _positive, _Section

#: Mesh presets known to :mod:`fenics_barring.mesh` (its ``PRESETS`` dict).
MESH_PRESETS = ("paper", "medium", "coarse")

#: Prony weights of the paper, shear and bulk alike (one term per decade of τ).
PAPER_PRONY_WEIGHTS = (0.0291, 0.0292, 0.0329, 0.0341, 0.0365, 0.0397, 0.0363, 0.0410, 0.0423, 0.0408)
#: Prony relaxation times of the paper, s.
PAPER_PRONY_TAU = (1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0, 100.0, 1000.0, 10000.0)

ROTATION_SCHEDULES = ("table", "constant", *schedule.NAMED_SCHEDULES)
SOLVER_PATHS = ("fast", "reference")
STABLE_STEPS = ("power", "altitude")
KINEMATICS = kinematics.KINDS
IMPERFECTION_TAPERS = ("linear", "none")
CONTACT_NORMALS = ("start", "predicted")
MATING_SUPPORTS = ("fixed", "spring")
#: largest order n of a cover out-of-roundness harmonic
MAX_HARMONIC_ORDER = 1000
#: imperfection amplitudes (run-out, each harmonic, their sum, lower eccentricity) must be below this x thickness
MAX_IMPERFECTION = 0.1


@dataclass(frozen=True)
class Geometry(_Section):
    """Cross-section of the rolls, m.

    Attributes:
        outer_radius: outer radius of the upper roll including the cover, m.
        thickness: cover thickness, m (0 < thickness < outer_radius).
        width: axial length of the rolls, m: the plane-strain width that turns per-width
            quantities of the 2D model into forces, masses and energies.
        lower_radius: radius of the rigid lower cylinder (the mating roll), m; ``mating_roll.radius``
            sets the same value under the mating roll's own name (:class:`MatingRoll`).
    """

    SECTION: ClassVar[str] = "geometry"
    outer_radius: float = 0.21
    thickness: float = 0.007
    width: float = 0.15
    lower_radius: float = 0.4

    def _validate(self):
        for name in ("outer_radius", "thickness", "width", "lower_radius"):
            _positive(f"{self.SECTION}.{name}", getattr(self, name))
        if self.thickness >= self.outer_radius:
            raise CaseError(f"geometry.thickness = {_fmt(self.thickness)} must be < "
                            f"geometry.outer_radius = {_fmt(self.outer_radius)}")

    @property
    def inner_radius(self):
        """Radius of the cover's inner edge, bonded to the core, m."""
        return self.outer_radius - self.thickness

    @property
    def cover_area(self):
        """Cross-section area of the cover, m²."""
        return math.pi * (self.outer_radius**2 - self.inner_radius**2)


@dataclass(frozen=True)
class MeshSpec(_Section):
    """Cover mesh: a preset of :mod:`fenics_barring.mesh`, optionally with some values replaced.

    Attributes:
        preset: ``"paper"``, ``"medium"`` or ``"coarse"``; supplies every value not given here.
        size_outer: element size at the outer surface, m (> 0, at most the cover thickness).
        size_inner: element size at the inner edge, m (> 0, at most the cover thickness).
        structured: layered (structured) mesh instead of an unstructured one.
        layers: number of element layers through the thickness (>= 0).
        sectors: 0 (a free mesh), or the ring built of this many identical sectors, one meshed
            with periodic radial edges and the others its exact rotated copies (>= 8; 64 is the
            suggested value: docs/roundness.md).
    """

    SECTION: ClassVar[str] = "mesh"
    preset: str = "coarse"
    size_outer: float | None = None
    size_inner: float | None = None
    structured: bool | None = None
    layers: int | None = None
    sectors: int | None = None

    def _validate(self):
        _one_of(f"{self.SECTION}.preset", self.preset, MESH_PRESETS)
        if self.sectors is not None and not (self.sectors == 0 or self.sectors >= 8):  # 8 = mesh.MIN_SECTORS
            raise CaseError(f"{self.SECTION}.sectors = {_fmt(self.sectors)} must be 0 (a free mesh) "
                            "or an integer >= 8")
        for name in ("size_outer", "size_inner"):
            if getattr(self, name) is not None:
                _positive(f"{self.SECTION}.{name}", getattr(self, name))
        if self.layers is not None:
            _non_negative(f"{self.SECTION}.layers", self.layers)

    def overrides(self):
        """The values given explicitly, replacing the preset's: {name: value}."""
        names = ("size_outer", "size_inner", "structured", "layers", "sectors")
        return {name: getattr(self, name) for name in names if getattr(self, name) is not None}

    def params(self, geometry):
        """The mesher's parameters: the preset's, with ``geometry``'s radius and thickness and the overrides.

        Args:
            geometry: the case's :class:`Geometry`.

        Returns:
            A ``fenics_barring.mesh.MeshParams``.
        """
        from fenics_barring.mesh import PRESETS  # lazy: mesh needs gmsh and dolfinx

        return dataclasses.replace(PRESETS[self.preset], outer_radius=geometry.outer_radius,
                                   thickness=geometry.thickness, **self.overrides())


@dataclass(frozen=True)
class Material(_Section):
    """Linear viscoelastic cover: generalized Maxwell (Prony) model, docs/model.md, "Material".

    G(t) = G0 [1 − Σ g_i (1 − exp(−t/τ_i))] and K(t) = K0 [1 − Σ k_i (1 − exp(−t/τ_bulk,i))].

    Attributes:
        E0: instantaneous Young's modulus, Pa.
        nu: Poisson's ratio, in (−1, 0.5).
        density: mass density, kg/m³ (the paper scales 1500 up to 9000).
        g: shear Prony weights, each >= 0, sum < 1 (empty: elastic).
        k: bulk Prony weights, each >= 0, sum < 1.
        tau: shear relaxation times, s, > 0, one per entry of ``g``.
        tau_bulk: bulk relaxation times, s, > 0, one per entry of ``k``; defaults to ``tau``.
        temperature: operating temperature of the cover, °C; unset: the cover is at the
            temperature of its Prony series (a_T = 1).
        reference_temperature: temperature of ``tau`` and ``tau_bulk``, °C (needed with ``temperature``).
        wlf_c1, wlf_c2: WLF constants (-, K), both > 0, needed when ``temperature`` differs from
            ``reference_temperature``. The model relaxes with τ_i a_T, log₁₀ a_T =
            −C1 (T − T_ref)/(C2 + T − T_ref) (docs/model.md, "Covers from test data"), valid for
            T > T_ref − C2.
    """

    SECTION: ClassVar[str] = "material"
    E0: float = 3.5166e9
    nu: float = 0.35
    density: float = 9000.0
    g: tuple[float, ...] = PAPER_PRONY_WEIGHTS
    k: tuple[float, ...] = PAPER_PRONY_WEIGHTS
    tau: tuple[float, ...] = PAPER_PRONY_TAU
    tau_bulk: tuple[float, ...] | None = None
    temperature: float | None = None
    reference_temperature: float | None = None
    wlf_c1: float | None = None
    wlf_c2: float | None = None

    def _validate(self):
        if self.tau_bulk is None:
            object.__setattr__(self, "tau_bulk", self.tau)
        self._validate_temperature()
        _positive(f"{self.SECTION}.E0", self.E0)
        if not -1.0 < self.nu < 0.5:
            raise CaseError(f"{self.SECTION}.nu = {_fmt(self.nu)} is outside the allowed range (-1, 0.5)")
        _positive(f"{self.SECTION}.density", self.density)
        for weights, times in (("g", "tau"), ("k", "tau_bulk")):
            w, t = getattr(self, weights), getattr(self, times)
            if len(w) != len(t):
                raise CaseError(f"{self.SECTION}.{weights} has {len(w)} entries but {self.SECTION}.{times} has "
                                f"{len(t)}: they must have the same length")
            for i, value in enumerate(w):
                _non_negative(f"{self.SECTION}.{weights}[{i}]", value)
            for i, value in enumerate(t):
                _positive(f"{self.SECTION}.{times}[{i}]", value)
            if sum(w) >= 1.0:
                raise CaseError(f"{self.SECTION}.prony: sum of {weights} = {sum(w):.6g} must be < 1")

    def _validate_temperature(self):
        for name in ("wlf_c1", "wlf_c2"):
            if getattr(self, name) is not None:
                _positive(f"{self.SECTION}.{name}", getattr(self, name))
        if self.temperature is None:
            return
        if self.reference_temperature is None:
            raise CaseError(f"{self.SECTION}.temperature is set but {self.SECTION}.reference_temperature (the "
                            "temperature of the Prony series, °C) is not")
        if self.temperature == self.reference_temperature:
            return
        if self.wlf_c1 is None or self.wlf_c2 is None:
            raise CaseError(f"{self.SECTION}.temperature = {_fmt(self.temperature)} differs from "
                            f"{self.SECTION}.reference_temperature = {_fmt(self.reference_temperature)}: "
                            f"{self.SECTION}.wlf_c1 and {self.SECTION}.wlf_c2 are needed")
        lowest = self.reference_temperature - self.wlf_c2
        if self.temperature <= lowest:
            raise CaseError(f"{self.SECTION}.temperature = {_fmt(self.temperature)} must be > "
                            f"reference_temperature - wlf_c2 = {_fmt(lowest)} °C (where the WLF shift is defined)")

    @property
    def shift_factor(self):
        """a_T (-): the Prony series relaxes with τ_i a_T at ``temperature`` (:func:`material.shift_factor`)."""
        return shift_factor(self)

    def temperature_summary(self):
        """One line: the cover's temperature and a_T."""
        if self.temperature is None:
            return "cover at the temperature of its Prony series (a_T = 1)"
        line = (f"cover at {self.temperature:g} °C, Prony series at {self.reference_temperature:g} °C: "
                f"a_T = {self.shift_factor:.6g}")
        if self.temperature != self.reference_temperature:
            line += f" (WLF C1 = {self.wlf_c1:g}, C2 = {self.wlf_c2:g} K; relaxation times times a_T)"
        return line

    @property
    def G0(self):
        """Instantaneous shear modulus μ, Pa."""
        return self.E0 / (2.0 * (1.0 + self.nu))

    @property
    def K0(self):
        """Instantaneous (3D) bulk modulus E0 / (3 (1 − 2ν)), Pa."""
        return self.E0 / (3.0 * (1.0 - 2.0 * self.nu))

    @property
    def lam(self):
        """Instantaneous Lamé constant λ, Pa."""
        return self.E0 * self.nu / ((1.0 + self.nu) * (1.0 - 2.0 * self.nu))

    @property
    def c_d(self):
        """Dilatational wave speed sqrt((λ + 2μ) / ρ) with the instantaneous moduli, m/s."""
        return dilatational_speed(self.G0, self.K0, self.density)


@dataclass(frozen=True)
class Core(_Section):
    """Rigid core of the upper roll on its vertical support, for the full roll width.

    Attributes:
        total_mass: mass of the whole upper roll, core + cover, kg (the solver subtracts the
            cover's mass, which must therefore be smaller).
        stiffness: support spring, N/m.
        damping: support dashpot, N s/m.
    """

    SECTION: ClassVar[str] = "core"
    total_mass: float = 572.0
    stiffness: float = 51.8e6
    damping: float = 84.0

    def _validate(self):
        _positive("core.total_mass", self.total_mass)
        _non_negative("core.stiffness", self.stiffness)
        _non_negative("core.damping", self.damping)


@dataclass(frozen=True)
class Load(_Section):
    """Vertical force on the core centre, pushing the upper roll down onto the lower one.

    Attributes:
        force: final force for the full roll width, N (>= 0).
        ramp_time: duration of the linear ramp from 0, s (0: applied at once).
        kick_impulse: downward impulse given to the core at ``kick_time`` to excite its free
            vertical response (for the nipped eigenfrequency), N s (>= 0; 0: no kick).
        kick_time: when the kick is given, s (>= 0; needed when kick_impulse > 0).
    """

    SECTION: ClassVar[str] = "load"
    force: float = 50e3
    ramp_time: float = 2.0
    kick_impulse: float = 0.0
    kick_time: float | None = None

    def _validate(self):
        _non_negative("load.force", self.force)
        _non_negative("load.ramp_time", self.ramp_time)
        _non_negative("load.kick_impulse", self.kick_impulse)
        if self.kick_time is not None:
            _non_negative("load.kick_time", self.kick_time)
        elif self.kick_impulse > 0:
            raise CaseError(f"load.kick_impulse = {_fmt(self.kick_impulse)} needs load.kick_time (s, >= 0)")

    def force_at(self, t):
        """Force at time ``t`` (s), N, for the full roll width."""
        return schedule.load(t, self.force, self.ramp_time)


@dataclass(frozen=True)
class Rotation(_Section):
    """Prescribed rotation speed ω(t) of the core.

    Attributes:
        schedule: ``"table"`` (piecewise linear through ``times``/``omega``), ``"constant"``
            (``omega`` a number), or a named schedule of the paper, ``"paper-fig3"`` or
            ``"paper-fig6"`` (:data:`fenics_barring.schedule.NAMED_SCHEDULES`), which takes
            neither ``times`` nor ``omega``.
        times: breakpoints, s, strictly increasing from 0 (table only; default [0, 5]).
        omega: ω at the breakpoints, rad/s (table; default [0, 146.1]) or the constant ω
            (constant; default 146.1).
    """

    SECTION: ClassVar[str] = "rotation"
    schedule: str = "table"
    times: tuple[float, ...] | None = None
    omega: float | tuple[float, ...] | None = None

    def _validate(self):
        _one_of("rotation.schedule", self.schedule, ROTATION_SCHEDULES)
        if self.schedule == "table":
            self._validate_table()
            return
        if self.times is not None:
            raise CaseError(f"rotation.times is not used by schedule {_fmt(self.schedule)}: remove it")
        if self.schedule == "constant":
            omega = schedule.BARRING_OMEGA if self.omega is None else self.omega
            if not isinstance(omega, float):
                raise CaseError(f"rotation.omega = {_fmt(omega)} must be a number for schedule \"constant\"")
            object.__setattr__(self, "omega", omega)
        elif self.omega is not None:
            raise CaseError(f"rotation.omega is not used by schedule {_fmt(self.schedule)}: remove it")

    def _validate_table(self):
        if self.times is None:
            object.__setattr__(self, "times", (0.0, 5.0))
        if self.omega is None:
            object.__setattr__(self, "omega", (0.0, schedule.BARRING_OMEGA))
        times, omega = self.times, self.omega
        if not times or times[0] != 0.0 or any(b <= a for a, b in zip(times, times[1:])):
            raise CaseError(f"rotation.times = {_fmt(times)} must be strictly increasing, starting at 0")
        if not isinstance(omega, tuple) or len(omega) != len(times):
            raise CaseError(f"rotation.omega = {_fmt(omega)} must be a list of {len(times)} numbers "
                            f"(one per entry of rotation.times) for schedule \"table\"")

    def to_schedule(self):
        """The :class:`~fenics_barring.schedule.RotationSchedule` ω(t) described by this table.

        (Named ``to_schedule`` because ``schedule`` is the TOML key holding the schedule's kind.)
        """
        if self.schedule == "table":
            return schedule.RotationSchedule(self.times, self.omega)
        if self.schedule == "constant":
            return schedule.RotationSchedule.constant(self.omega)
        return schedule.RotationSchedule.named(self.schedule)


@dataclass(frozen=True)
class Contact(_Section):
    """Frictionless contact with the rigid lower cylinder.

    Attributes:
        enabled: whether the lower cylinder is there at all.
        removal_time: time at which the lower cylinder is withdrawn, s (default: never).
        normal: direction of the kinematic correction (:mod:`fenics_barring.contact`):
            ``"start"``, the normal at the node's position at the start of the step
            (frictionless to second order), or ``"predicted"``, the normal at the predicted
            position (the closest point on the circle).
    """

    SECTION: ClassVar[str] = "contact"
    enabled: bool = True
    removal_time: float | None = None
    normal: str = "start"

    def _validate(self):
        if self.removal_time is not None:
            _non_negative("contact.removal_time", self.removal_time)
        _one_of("contact.normal", self.normal, CONTACT_NORMALS)


@dataclass(frozen=True)
class MatingRoll(_Section):
    """The mating (lower) roll: a rigid roll of its own radius, turning at its own speed, on its own support.

    Its mass, stiffness and damping are for the full roll width, as the core's (:class:`Core`); the
    solver divides them by ``geometry.width`` (:meth:`fenics_barring.config.case.Case.mating_per_width`).
    The support is vertical only: the contact is frictionless and the nip's normal at rest is
    vertical, so a horizontal degree of freedom would be driven only by the nip's tilt (the
    horizontal contact resultant, which changes sign about the nip centre), a second-order
    effect the barring mode does not couple to; the upper roll's core is vertical only too.
    Its eccentricity is ``imperfection.lower_eccentricity`` / ``lower_phase`` (an imperfection
    among the others, checked with them against the cover thickness); it turns at the mating
    roll's own speed ω_l = speed_ratio · ω R_u / R_l.

    Attributes:
        radius: R_l, m (> 0); default ``geometry.lower_radius`` (the key of older case files;
            giving both with different values is an error).
        support: ``"fixed"``: rigidly supported in the lab (massless, immobile; the default), or
            ``"spring"``: a rigid mass on a vertical spring and dashpot.
        mass: the mating roll's mass, kg (> 0; ``"spring"`` only, and needed there).
        stiffness: its vertical support spring, N/m (> 0; ``"spring"`` only, and needed there:
            without it the load would push the roll away).
        damping: its vertical support dashpot, N s/m (>= 0; ``"spring"`` only; default 0).
        speed_ratio: surface speed of the mating roll over the upper roll's, ω_l R_l / (ω R_u)
            (> 0; 1: rolling without slip). The contact is frictionless, so it acts only through
            the turning eccentricity.
        inner_radius: a cover on the mating roll: the radius of its inner edge, bonded to the roll's
            rigid core, m (0 < inner_radius < radius); its outer radius is ``radius``. Unset: a rigid
            roll without a cover (the default). The cover's material is the ``[mating_roll.material]``
            table (:class:`MatingMaterial`, the paper's cover unless given) and its mesh the
            ``[mating_roll.mesh]`` table (:class:`MatingMesh`).
    """

    SECTION: ClassVar[str] = "mating_roll"
    radius: float | None = None
    support: str = "fixed"
    mass: float | None = None
    stiffness: float | None = None
    damping: float | None = None
    speed_ratio: float = 1.0
    inner_radius: float | None = None

    def _validate(self):
        if self.radius is not None:
            _positive("mating_roll.radius", self.radius)
        if self.inner_radius is not None:
            _positive("mating_roll.inner_radius", self.inner_radius)
        _one_of("mating_roll.support", self.support, MATING_SUPPORTS)
        _positive("mating_roll.speed_ratio", self.speed_ratio)
        if self.support == "fixed":
            for name in ("mass", "stiffness", "damping"):
                if getattr(self, name) is not None:
                    raise CaseError(f"mating_roll.{name} = {_fmt(getattr(self, name))} needs "
                                    'mating_roll.support = "spring" (a fixed mating roll has no mass or support)')
            return
        for name in ("mass", "stiffness"):
            if getattr(self, name) is None:
                raise CaseError(f'mating_roll.support = "spring" needs mating_roll.{name} (> 0)')
            _positive(f"mating_roll.{name}", getattr(self, name))
        if self.damping is not None:
            _non_negative("mating_roll.damping", self.damping)

    @property
    def sprung(self):
        """Whether the mating roll moves (``support = "spring"``)."""
        return self.support == "spring"

    @property
    def covered(self):
        """Whether the mating roll carries a cover (``inner_radius`` set)."""
        return self.inner_radius is not None


@dataclass(frozen=True)
class MatingMaterial(Material):
    """The mating roll's cover material, ``[mating_roll.material]``: the keys, defaults and rules of
    :class:`Material` (a Prony series as ``material fit`` writes it), for the second cover."""

    SECTION: ClassVar[str] = "mating_roll.material"


@dataclass(frozen=True)
class MatingMesh(MeshSpec):
    """The mating roll's cover mesh, ``[mating_roll.mesh]``: the keys, defaults and rules of :class:`MeshSpec`
    (a preset, sizes, a round mesh of identical sectors), on the mating roll's radius and cover thickness."""

    SECTION: ClassVar[str] = "mating_roll.mesh"


@dataclass(frozen=True)
class Solver(_Section):
    """Explicit time integration.

    Attributes:
        safety_factor: time step as a fraction of the stable-step bound, in (0, 2]; above 1 the
            scheme is expected to go unstable (a warning is logged, and the instability guard
            stops the run).
        path: ``"fast"`` (compiled element loop) or ``"reference"`` (readable dolfinx assembly).
        prony_multirate: update slow Prony terms every m_i steps (docs/model.md, "Material").
        stable_step: the stable-step bound the safety factor multiplies: ``"power"``, 2/ω_max of
            M⁻¹K by power iteration at start-up (docs/model.md, "Time integration and energy"), or
            ``"altitude"``, L_min/c_d (docs/model.md, "Time integration and energy").
        max_energy_error: instability guard: the run stops once the relative energy error
            exceeds this, in (0, 1].
        max_displacement: instability guard: the run stops once the core displacement |y|
            exceeds this, m (> 0; default 10 mm, beyond the cover's thickness: after contact
            removal the core hangs on its spring, 0.97 mm below under the paper's load).
        kinematics: strain measure of the body-frame displacement (:mod:`fenics_barring.kinematics`):
            ``"green-lagrange"`` (objective, finite rotations, docs/model.md, "Objective strain"),
            ``"linear"`` (small strain), or a hypoelastic rate form, the corotated strain accumulated step
            by step (not closed over a deformation cycle: docs/formulation.md, "Rate forms"):
            ``"green-naghdi"`` (the frame is the polar rotation of F, the corotational frame of
            ABAQUS/Explicit) or ``"jaumann"`` (the frame follows the spin, the rate of ABAQUS/Standard).
        bulk_viscosity: numerical damping [b1, b2] (-), each >= 0: ABAQUS/Explicit's linear and quadratic
            bulk viscosity (docs/model.md, "Numerical damping", :mod:`fenics_barring.numerical_damping`);
            [0, 0] (the paper's) is off.
        stiffness_damping: numerical damping β, s (>= 0): the viscous stress β C0 : Ė of the instantaneous
            moduli (Rayleigh stiffness-proportional damping, :mod:`fenics_barring.numerical_damping`); 0 is off,
            5e-8 the recommended value for a cover without a fast Prony term (``numerical_damping.RECOMMENDED``).
    """

    SECTION: ClassVar[str] = "solver"
    safety_factor: float = 0.9
    path: str = "fast"
    prony_multirate: bool = True
    stable_step: str = "power"
    max_energy_error: float = 0.05
    max_displacement: float = 0.01
    kinematics: str = "green-lagrange"
    bulk_viscosity: tuple[float, ...] = (0.0, 0.0)
    stiffness_damping: float = 0.0

    def _validate(self):
        if not 0.0 < self.safety_factor <= 2.0:
            raise CaseError(f"solver.safety_factor = {_fmt(self.safety_factor)} is outside the allowed range (0, 2]")
        if not 0.0 < self.max_energy_error <= 1.0:
            raise CaseError(f"solver.max_energy_error = {_fmt(self.max_energy_error)} is outside the allowed "
                            "range (0, 1]")
        _positive("solver.max_displacement", self.max_displacement)
        _one_of("solver.path", self.path, SOLVER_PATHS)
        _one_of("solver.stable_step", self.stable_step, STABLE_STEPS)
        _one_of("solver.kinematics", self.kinematics, KINEMATICS)
        if len(self.bulk_viscosity) != 2:
            raise CaseError(f"solver.bulk_viscosity = {_fmt(self.bulk_viscosity)} must be a list [b1, b2] of two "
                            "numbers, each >= 0")
        for i, value in enumerate(self.bulk_viscosity):
            _non_negative(f"solver.bulk_viscosity[{i}]", value)
        _non_negative("solver.stiffness_damping", self.stiffness_damping)


@dataclass(frozen=True)
class Output(_Section):
    """What a run writes.

    Attributes:
        interval: sampling interval of the time series, s (> 0).
        xdmf_interval: interval between XDMF snapshots of the cover, s (0: none).
        profile_interval: interval between saved outer-surface radial-displacement profiles, s (0: none).
        profile_times: further times at which a surface profile is saved, s (each >= 0).
        progress: show a progress bar.
        checkpoint_interval: wall-clock time between checkpoints, s (0: only on SIGTERM/SIGINT
            and at the end).
    """

    SECTION: ClassVar[str] = "output"
    interval: float = 1e-4
    xdmf_interval: float = 0.01
    profile_interval: float = 0.0
    profile_times: tuple[float, ...] = ()
    progress: bool = True
    checkpoint_interval: float = 600.0

    def _validate(self):
        _positive("output.interval", self.interval)
        _non_negative("output.checkpoint_interval", self.checkpoint_interval)
        _non_negative("output.xdmf_interval", self.xdmf_interval)
        _non_negative("output.profile_interval", self.profile_interval)
        for i, value in enumerate(self.profile_times):
            _non_negative(f"output.profile_times[{i}]", value)


@dataclass(frozen=True)
class Imperfection(_Section):
    """Physical forcing of a round roll (docs/model.md, "Roundness and imperfections"); the default is a perfect
    roll.

    Geometry and kinematics are :mod:`fenics_barring.imperfections`. Angles are polar angles
    from +x, counter-clockwise; φ is measured in the body frame about the cover's own axis.
    Every amplitude must be below 0.1 x geometry.thickness (checked by :class:`Case`).

    Attributes:
        runout: core run-out e, m (>= 0): the cover's axis (and the bonded inner edge with it)
            sits e from the rotation axis, at body angle ``runout_phase``.
        runout_phase: φ_e, rad, in [-2π, 2π].
        cover_harmonics: out-of-roundness of the stress-free cover, a list of [n, a_n, φ_n]:
            order n (an integer 1..1000, each at most once), amplitude a_n (m, either sign),
            phase φ_n (rad, in [-2π, 2π]); the outer radius is r(φ) = R + Σ a_n cos(nφ + φ_n).
        taper: how the harmonics go through the thickness: ``"linear"``, a_n (r - r_i)/(R - r_i),
            zero at the bonded inner edge (docs/model.md, "Roundness and imperfections"); ``"none"``, a_n at
            every radius, so the bonded edge (the core's surface) is out of round too.
        lower_eccentricity: e_l, m (>= 0): the lower cylinder's centre of rotation is e_l from its
            geometric centre; the eccentricity turns with the lower cylinder, at ω R_u/R_l.
        lower_phase: φ_l, rad, in [-2π, 2π]: lab angle of the eccentricity at θ = 0.
    """

    SECTION: ClassVar[str] = "imperfection"
    runout: float = 0.0
    runout_phase: float = 0.0
    cover_harmonics: tuple[tuple[float, ...], ...] = ()
    taper: str = "linear"
    lower_eccentricity: float = 0.0
    lower_phase: float = 0.0

    def __post_init__(self):
        for f in dataclasses.fields(self):
            if f.name != "cover_harmonics":
                object.__setattr__(self, f.name, _coerce(f"imperfection.{f.name}", getattr(self, f.name), f.type))
        object.__setattr__(self, "cover_harmonics", self._coerce_harmonics(self.cover_harmonics))
        self._validate()

    @staticmethod
    def _coerce_harmonics(value):
        """[[n, a, φ], ...] → ((int n, float a, float φ), ...), checked entry by entry."""
        label = "imperfection.cover_harmonics"
        if not isinstance(value, (list, tuple)):
            raise CaseError(f"{label} = {_fmt(value)} must be a list of [n, amplitude, phase] lists")
        out = []
        for i, entry in enumerate(value):
            if not isinstance(entry, (list, tuple)) or len(entry) != 3:
                raise CaseError(f"{label}[{i}] = {_fmt(entry)} must be a list [n, amplitude (m), phase (rad)]")
            n = _coerce(f"{label}[{i}][0]", entry[0], int)
            if not 1 <= n <= MAX_HARMONIC_ORDER:
                raise CaseError(f"{label}[{i}][0] = {n} (the order n) is outside the allowed range "
                                f"1..{MAX_HARMONIC_ORDER}")
            if any(n == m for m, _, _ in out):
                raise CaseError(f"{label}[{i}][0] = {n}: order n = {n} is given twice")
            out.append((n, _coerce(f"{label}[{i}][1]", entry[1], float),
                        _phase(f"{label}[{i}][2]", _coerce(f"{label}[{i}][2]", entry[2], float))))
        return tuple(out)

    def _validate(self):
        _non_negative("imperfection.runout", self.runout)
        _non_negative("imperfection.lower_eccentricity", self.lower_eccentricity)
        _phase("imperfection.runout_phase", self.runout_phase)
        _phase("imperfection.lower_phase", self.lower_phase)
        _one_of("imperfection.taper", self.taper, IMPERFECTION_TAPERS)

    def check_geometry(self, geometry):
        """Raise :class:`CaseError` unless every amplitude is below 0.1 x ``geometry.thickness``."""
        limit = MAX_IMPERFECTION * geometry.thickness
        bound = f"{MAX_IMPERFECTION:g} x geometry.thickness = {limit:.6g}"
        for name in ("runout", "lower_eccentricity"):
            if getattr(self, name) >= limit:
                raise CaseError(f"imperfection.{name} = {_fmt(getattr(self, name))} must be < {bound}")
        for i, (_, a, _) in enumerate(self.cover_harmonics):
            if abs(a) >= limit:
                raise CaseError(f"imperfection.cover_harmonics[{i}][1] = {_fmt(a)} must be smaller in magnitude "
                                f"than {bound}")
        total = sum(abs(a) for _, a, _ in self.cover_harmonics)
        if total >= limit:
            raise CaseError(f"imperfection.cover_harmonics: sum of |amplitude| = {total:.6g} must be < {bound}")

    @property
    def is_perfect(self):
        """No imperfection at all (zero run-out, no harmonics with a nonzero amplitude, zero lower eccentricity)."""
        return self.runout == 0.0 and self.lower_eccentricity == 0.0 and all(a == 0.0 for _, a, _ in
                                                                            self.cover_harmonics)


def _phase(label, value):
    if not abs(value) <= 2.0 * math.pi:
        raise CaseError(f"{label} = {_fmt(value)} is outside the allowed range [-2π, 2π] (rad)")
    return value


#: Tables inside a table ([mating_roll.material]): {table: {sub-table: dataclass}}, allowed only with a cover.
SUBSECTIONS = {"mating_roll": {"material": MatingMaterial, "mesh": MatingMesh}}

#: The TOML tables of a case file and their dataclasses.
SECTIONS = {cls.SECTION: cls for cls in (Geometry, MeshSpec, Material, Core, Load, Rotation, Contact,
                                          MatingRoll, Solver, Output, Imperfection)}
