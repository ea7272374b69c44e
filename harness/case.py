"""Benchmark case schema (pydantic 2).

A case file is data: it names a scene (a generated polydisperse packing or explicit bodies), the
material, the protocol (preparation, compaction, shear), the numerics, the analysis settings and
the checks. Every field documents its unit.

Units. The harness is unit-agnostic; the shipped cases use the smallest diameter as length unit
(``D_min = 1``), the solid density as mass unit (``rho = 1``) and a stiffness scale for force.
Stresses are 2D (force per unit length), as in the paper and as YADE's ``getStress()*Lz``.
Shear strains and "strain time" are dimensionless (``t * gdot``).

Loading (line numbers, duplicated keys, tags) lives in :mod:`harness.caseio`; this module only
says what a valid case is. Cross-field rules live in
:func:`harness.case_rules.cross_field_problems`, each returning the field path it concerns so that
the loader can point at the YAML line.
"""
from __future__ import annotations

import math
from typing import Annotated, Literal, Optional, Union

from pydantic import AfterValidator, BaseModel, ConfigDict, Field

Tier = Literal["analytic", "ci", "demo", "validation", "paper"]


def _registered_engine(name: str) -> str:
    """An engine name must be registered (built-in or an entry point, harness.engines.registry)."""
    from harness.engines.registry import EngineRegistryError, get

    try:
        get(name)
    except EngineRegistryError as exc:
        raise ValueError(str(exc)) from None
    return name


#: An engine name: lower case, digits and '_' (it names a directory and a case-file entry); the
#: registry checks entry-point names against the same pattern.
ENGINE_NAME_PATTERN = r"^[a-z][a-z0-9_]{0,31}$"
#: An engine of the registry: 'reference', 'yade', or one registered through the entry point
#: group granulence_harness.engines (docs/own_engine.md).
EngineName = Annotated[str, Field(pattern=ENGINE_NAME_PATTERN,
                                  json_schema_extra={"examples": ["reference", "yade"]}),
                       AfterValidator(_registered_engine)]


def _distinct(names: list[str]) -> list[str]:
    if len(set(names)) != len(names):
        raise ValueError("an engine is listed twice; list each once")
    return names

#: Scalar observables a case may check, engine against engine or against the paper.
ObservableName = Literal[
    "solid_fraction",
    "coordination",
    "coordination_nonrattler",
    "flatness_short",
    "flatness_long",
    "flatness_step",
    "spectral_exponent",
    "diffusion_exponent",
    "diffusion_exponent_single",
    "friction_coefficient",
]

#: Closed-form quantities of two-body scenes (see harness.analytic).
AnalyticQuantity = Literal[
    "contact_duration",
    "restitution_coefficient",
    "sliding_force_ratio",
    "final_spin",
    "stick_oscillation_period",
]

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
Fraction01 = Annotated[float, Field(ge=0, lt=1, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
Vec2 = Annotated[list[FiniteFloat], Field(min_length=2, max_length=2)]
PositiveVec2 = Annotated[list[PositiveFloat], Field(min_length=2, max_length=2)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, validate_default=True)


# --------------------------------------------------------------------------------------- packing
class DiameterDistribution(_Model):
    """Disc diameters, uniform in ``[d_min, d_max]`` (the paper: ``d_max = 3 d_min``)."""

    distribution: Literal["uniform"] = Field(
        "uniform", description="Diameters drawn uniformly in [d_min, d_max]. Equal bounds: monodisperse.")
    d_min: PositiveFloat = Field(1.0, description="Smallest diameter [length].")
    d_max: PositiveFloat = Field(3.0, description="Largest diameter [length], >= d_min.")

    @property
    def mean(self) -> float:
        """Mean diameter [length] of the uniform distribution."""
        return 0.5 * (self.d_min + self.d_max)

    @property
    def mean_area(self) -> float:
        """Mean disc area ``<pi D^2/4>`` [length^2] of the uniform distribution."""
        a, b = self.d_min, self.d_max
        return math.pi / 4.0 * (a * a + a * b + b * b) / 3.0


class GeneratedPacking(_Model):
    """A seeded loose packing, compacted by the reference engine to ``protocol.pressure``."""

    kind: Literal["generated"] = Field(description="Scene kind: 'generated' (random packing).")
    n_particles: int = Field(ge=2, le=10_000_000, description="Number of discs N [-].")
    diameter: DiameterDistribution = Field(default_factory=DiameterDistribution,
                                           description="Diameter distribution [length].")
    seed: int = Field(ge=0, lt=2**63, description="Seed of the random placement [-].")
    loose_solid_fraction: float = Field(
        0.5, gt=0, le=0.6,
        description="Solid fraction of the random non-overlapping start [-] (random sequential "
                    "addition; 0.6 is close to what it can reach).")
    aspect_ratio: float = Field(
        1.0, ge=0.9, le=2.0,
        description="Cell height/width [-]. Above 0.866 YADE's flip rule only ever flips the "
                    "second cell vector (docs/yade_step.md §6.5); 0.9 keeps a margin.")


class Body(_Model):
    """One disc of an explicit scene."""

    radius: PositiveFloat = Field(description="Disc radius [length].")
    position: Vec2 = Field(description="Centre (x, y) [length], unwrapped.")
    velocity: Vec2 = Field(default_factory=lambda: [0.0, 0.0], description="Velocity [length/time].")
    angular_velocity: float = Field(0.0, description="Spin about z [rad/time].")


class ExplicitPacking(_Model):
    """A few bodies placed by hand in a fixed rectangular periodic cell (analytic scenes)."""

    kind: Literal["explicit"] = Field(description="Scene kind: 'explicit' (listed bodies).")
    cell: PositiveVec2 = Field(description="Cell width and height [length].")
    bodies: list[Body] = Field(min_length=1, max_length=10_000, description="The discs.")


Packing = Annotated[Union[GeneratedPacking, ExplicitPacking], Field(discriminator="kind")]


# -------------------------------------------------------------------------------------- material
class Material(_Model):
    """Linear spring-dashpot-free contact law of YADE's FrictPhys (docs/yade_step.md §4-§5)."""

    density: PositiveFloat = Field(description="Solid density rho [mass/length^3]; disc mass rho*pi*r^2*t.")
    thickness: PositiveFloat = Field(1.0, description="Disc thickness t [length] (a mass scale only).")
    young: PositiveFloat = Field(
        description="YADE 'young' E [force/length^2]: normal stiffness kn = 2E r_i r_j/(r_i + r_j) "
                    "[force/length].")
    poisson: float = Field(
        ge=0, le=1, allow_inf_nan=False,
        description="YADE 'poisson' = ks/kn [-] (not a Poisson ratio).")
    friction_coefficient: Optional[float] = Field(
        None, ge=0, le=100, allow_inf_nan=False,
        description="Coulomb coefficient mu = tan(phi) [-]; give this or friction_angle.")
    friction_angle: Optional[float] = Field(
        None, ge=0, lt=math.pi / 2, allow_inf_nan=False,
        description="Friction angle phi [rad]; give this or friction_coefficient.")
    rotation: bool = Field(
        True, description="Discs rotate (the torques of the tangential forces are integrated). "
                          "false drops the rotational degree of freedom: every disc keeps the "
                          "mean-field spin of the imposed flow (-L_xy/2 once sheared), i.e. no "
                          "rotational fluctuation. Changes the physics; reference engine only, "
                          "and only with friction (a frictionless disc feels no torque).")

    @property
    def friction_angle_rad(self) -> float:
        """The friction angle [rad] both engines use; YADE takes tan() of it itself."""
        if self.friction_angle is not None:
            return float(self.friction_angle)
        return math.atan(float(self.friction_coefficient or 0.0))

    @property
    def tan_friction(self) -> float:
        """``tan(phi)`` [-], computed exactly as YADE does (libm tan of the angle)."""
        return math.tan(self.friction_angle_rad)


# -------------------------------------------------------------------------------------- protocol
class Preparation(_Model):
    """Isotropic compaction of the loose packing to ``protocol.pressure`` (reference engine only).

    The result, with velocities zeroed and contact history dropped, is the initial-state file that
    both engines start from.
    """

    strain_rate_max: PositiveFloat = Field(description="Largest cell strain rate of the servo [1/time].")
    gain: PositiveFloat = Field(1.0, description="Servo gain g [-]: rate = max*clip(g*(P-P0)/P0, -1, 1).")
    damping: Fraction01 = Field(0.2, description="Non-viscous (Cundall) damping during preparation [-].")
    pressure_tolerance: float = Field(0.01, gt=0, lt=1, description="Stop when |P-P0|/P0 is below this [-].")
    unbalanced_force: float = Field(
        0.01, gt=0, lt=1,
        description="...and when mean |net force| / mean contact force is below this [-].")
    max_steps: int = Field(2_000_000, ge=1, description="Give up after this many steps [-].")


class Compaction(_Model):
    """A fixed number of isotropic servo steps run by both engines from the initial state."""

    steps: int = Field(ge=1, le=100_000_000, description="Number of time steps [-].")
    strain_rate_max: PositiveFloat = Field(description="Largest cell strain rate [1/time].")
    gain: PositiveFloat = Field(1.0, description="Servo gain g [-].")
    damping: Fraction01 = Field(0.0, description="Non-viscous damping [-].")


class Shear(_Model):
    """Simple shear ``L = [[0, gdot], [0, eps_dot]]`` with the sigma_yy servo (or fixed height)."""

    inertial_number: Optional[float] = Field(
        None, gt=0, le=1, allow_inf_nan=False,
        description="I = gdot*D_mean*sqrt(rho*t/P0) [-]; give this, shear_rate, or "
                    "numerics.strain_per_step (which derives it).")
    shear_rate: Optional[float] = Field(
        None, gt=0, allow_inf_nan=False,
        description="gdot [1/time]; give this, inertial_number, or numerics.strain_per_step.")
    strain: PositiveFloat = Field(description="Total shear strain gamma [-].")
    volume: Literal["servo", "fixed"] = Field(
        "servo", description="'servo': sigma_yy held at -P0 by the cell height; 'fixed': constant height.")
    strain_rate_max: Optional[PositiveFloat] = Field(
        None, description="Largest vertical strain rate of the servo [1/time] (servo only).")
    gain: PositiveFloat = Field(1.0, description="Servo gain g [-].")
    damping: Fraction01 = Field(0.0, description="Non-viscous damping during shear [-].")


class Free(_Model):
    """Bodies move in a fixed cell, no servo (analytic scenes)."""

    duration: PositiveFloat = Field(description="Simulated time [time].")
    damping: Fraction01 = Field(0.0, description="Non-viscous damping [-].")


class Protocol(_Model):
    """What happens to the scene, in order: preparation, compaction, shear; or free motion."""

    pressure: Optional[PositiveFloat] = Field(
        None, description="Confining pressure P0 [force/length] (2D) for the servos and I.")
    preparation: Optional[Preparation] = Field(None, description="Compaction of the generated packing.")
    compaction: Optional[Compaction] = Field(None, description="Isotropic servo phase in both engines.")
    shear: Optional[Shear] = Field(None, description="Shear phase.")
    free: Optional[Free] = Field(None, description="Free motion (explicit scenes).")


# -------------------------------------------------------------------------------------- numerics
class Output(_Model):
    """Which frames the engines write to ``trajectory.h5``."""

    frame_steps: Optional[int] = Field(None, ge=1, description="A frame every this many steps [-].")
    frame_strain: Optional[PositiveFloat] = Field(
        None, description="A frame every this much shear strain [-] (shear phase); give this or frame_steps.")
    contacts_every: int = Field(1, ge=1, description="Contacts are stored in every k-th frame [-].")
    bursts_every: int = Field(
        10, ge=0, description="A burst (the non-affine displacement at log-spaced steps, 1 step up to "
                              "one frame interval, after a shear frame) starts at every shear frame "
                              "whose number is a multiple of this and of contacts_every; 0: none [-].")


class Numerics(_Model):
    """Time step and engine settings."""

    dt_factor: float = Field(
        gt=0, allow_inf_nan=False,
        description="dt = dt_factor * sqrt(m_min/kn_max) [-]; must stay below the leapfrog bound "
                    "(sqrt(2) normal mode; sqrt(2/(3*poisson)) with friction, rotation included; "
                    "sqrt(2) with friction and material.rotation false).")
    strain_per_step: Optional[float] = Field(
        None, gt=0, le=1e-2, allow_inf_nan=False,
        description="Shear strain per time step gdot*dt [-] (the paper's 1e-7). dt is fixed by "
                    "dt_factor and the stiffness (material.young), so this derives the shear rate "
                    "gdot = strain_per_step/dt and the inertial number; protocol.shear must then "
                    "give neither inertial_number nor shear_rate.")
    skin: float = Field(0.15, gt=0, le=1, description="Verlet skin [mean diameters].")
    variant: Literal["exact", "fast"] = Field(
        "exact", description="Reference engine arithmetic: 'exact' mirrors YADE (no fastmath), 'fast' allows fastmath.")
    threads: int = Field(1, ge=1, le=256, description="numba threads of the reference engine [-].")
    beyond_linear_bound: bool = Field(
        False, description="Accept dt_factor at or above the leapfrog linear bound, to measure what "
                           "a step between it and the measured bound (python -m harness.stability) "
                           "does to the observables; a run that blows up stops with an error. Only "
                           "validation reads it: it is not part of the case's identity.")
    output: Output = Field(description="Frame output.")
    checkpoint_every_s: PositiveFloat = Field(300.0, description="Wall time between checkpoints [s].")


# -------------------------------------------------------------------------------------- analysis
class Analysis(_Model):
    """Settings of the observables (docs/observables.md). Strains are dimensionless, lengths in mean diameters."""

    steady_state_strain: Optional[float] = Field(
        None, ge=0, allow_inf_nan=False,
        description="Shear strain from which the flow is steady [-]; None: detected from the stress.")
    tau_min: Optional[PositiveFloat] = Field(
        None, description="Smallest time window [strain]; None: one frame interval.")
    tau_max: PositiveFloat = Field(1.0, description="Largest time window [strain].")
    n_tau: int = Field(20, ge=2, le=200, description="Number of log-spaced windows [-].")
    flatness_short_tau: Optional[PositiveFloat] = Field(
        None, description="Window of the 'flatness_short' check [strain]; None: one time step "
                          "(the one-step fluctuating velocities; the paper's finest resolution).")
    flatness_long_tau: PositiveFloat = Field(0.2, description="Window of the 'flatness_long' check [strain].")
    pdf_taus: list[PositiveFloat] = Field(
        [1e-3, 1e-1], min_length=2, max_length=2, description="Windows of the two velocity pdfs (paper Fig. 2) [strain].")
    spectrum_grid: PositiveFloat = Field(
        0.5, description="Unused: the spectrum is a direct Fourier sum over the discs, no grid "
                         "(kept so that older case files stay valid) [mean diameters].")
    spectrum_k_min: Optional[PositiveFloat] = Field(None, description="Fit range start [1/D]; None: D/L.")
    spectrum_k_max: PositiveFloat = Field(0.5, description="Fit range end [1/D].")
    diffusion_tau_min: Optional[PositiveFloat] = Field(None, description="Fit range start [strain]; None: tau_min.")
    diffusion_tau_max: Optional[PositiveFloat] = Field(None, description="Fit range end [strain]; None: tau_max.")
    n_blocks: int = Field(8, ge=2, le=1000, description=(
        "Fewest time origins a window needs [-]; the standard errors choose their blocks from "
        "the data (harness/stats.py: 2 tau_int and twice the window); 'fixed' errors in the "
        "observables' Python API use this many blocks."))


# ---------------------------------------------------------------------------------------- checks
class EngineCheck(_Model):
    """Engine against engine: ``|a-b| <= k*sqrt(se_a^2 + se_b^2) + floor``."""

    observable: ObservableName = Field(description="Observable name.")
    k: float = Field(3.0, ge=0, allow_inf_nan=False, description="Multiple of the combined standard error [-].")
    floor: float = Field(0.0, ge=0, allow_inf_nan=False, description="Absolute allowance [observable unit].")


class PaperCheck(_Model):
    """Engine against the paper: ``|a - paper| <= band``; the paper's value lives in harness.paper."""

    observable: ObservableName = Field(description="Observable name (a key of harness.paper.PAPER_VALUES).")
    band: PositiveFloat = Field(description="Half-width of the accepted band [observable unit].")
    reason: str = Field(min_length=1, max_length=500, description="One line on why the band is this wide.")


class AnalyticCheck(_Model):
    """Engine against a closed form computed from the scene (harness.analytic)."""

    quantity: AnalyticQuantity = Field(description="Closed-form quantity.")
    tolerance: PositiveFloat = Field(description="Accepted relative error [-].")
    source: str = Field(min_length=1, max_length=500, description="Where the closed form comes from.")


class Checks(_Model):
    """The verdicts a comparison produces."""

    engines: list[EngineCheck] = Field(default_factory=list, description="Engine against engine.")
    paper: list[PaperCheck] = Field(default_factory=list, description="Engine against the paper.")
    analytic: list[AnalyticCheck] = Field(default_factory=list, description="Engine against closed form.")


# -------------------------------------------------------------------------------------- ensemble
#: Two-sided level of the engine-against-engine test over an ensemble.
ENSEMBLE_LEVEL = 0.01


class Ensemble(_Model):
    """The same case from several packings (``packing.seed`` varied): every engine runs each
    packing, and engine-against-engine checks become Welch two-sample tests on the per-seed
    values (``harness compare CASE --seeds K`` gives ``n_seeds: K`` from the command line)."""

    seeds: Optional[list[Annotated[int, Field(ge=0, le=2**63 - 1)]]] = Field(
        None, min_length=2, max_length=256, description="Packing seeds, one run per engine each.")
    n_seeds: Optional[int] = Field(None, ge=2, le=256,
                                   description="Number of packings: seeds first_seed, first_seed + 1, ...")
    first_seed: Optional[int] = Field(None, ge=0, le=2**63 - 1,
                                      description="First seed with n_seeds; None: packing.seed.")
    level: float = Field(ENSEMBLE_LEVEL, gt=0, lt=0.5, allow_inf_nan=False,
                         description="Two-sided level of the engine-against-engine Welch test [-]: "
                                     "a check fails when p < level.")

    def seed_list(self, packing_seed: int) -> list[int]:
        """The seeds of the ensemble."""
        if self.seeds is not None:
            return list(self.seeds)
        first = packing_seed if self.first_seed is None else self.first_seed
        return [first + i for i in range(int(self.n_seeds or 0))]


# ------------------------------------------------------------------------------------------ case
class Case(_Model):
    """One benchmark case (a YAML file in ``cases/``)."""

    name: str = Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$",
                      description="Case name; used in folder names.")
    description: str = Field("", max_length=5000, description="Free text shown in reports (escaped).")
    tier: Tier = Field(description="Cost tier: analytic | ci | demo | validation | paper.")
    engines: Annotated[list[EngineName], AfterValidator(_distinct)] = Field(
        min_length=1, max_length=8,
        description="Engines that run this case by default (harness compare --engines picks others).")
    packing: Packing = Field(description="The scene.")
    material: Material = Field(description="Material and contact law.")
    protocol: Protocol = Field(description="Preparation, compaction, shear or free motion.")
    numerics: Numerics = Field(description="Time step and output.")
    analysis: Analysis = Field(default_factory=Analysis, description="Observable settings.")
    checks: Checks = Field(default_factory=Checks, description="Checks of the comparison.")
    ensemble: Optional[Ensemble] = Field(
        None, description="Run every engine on several packings (packing.seed varied); None: one.")


# ----------------------------------------------------------------------------- derived quantities
def radius_bounds(case: Case) -> tuple[float, float]:
    """Smallest and largest disc radius [length] the scene can hold."""
    p = case.packing
    if isinstance(p, GeneratedPacking):
        return 0.5 * p.diameter.d_min, 0.5 * p.diameter.d_max
    radii = [b.radius for b in p.bodies]
    return min(radii), max(radii)


def mean_diameter(case: Case) -> float:
    """Mean disc diameter D [length] (the paper's length unit)."""
    p = case.packing
    if isinstance(p, GeneratedPacking):
        return p.diameter.mean
    return 2.0 * sum(b.radius for b in p.bodies) / len(p.bodies)


def critical_time_step(case: Case) -> float:
    """``sqrt(m_min/kn_max)`` [time]: lightest disc on the stiffest contact (kn_max = E r_max)."""
    r_min, r_max = radius_bounds(case)
    m = case.material
    m_min = m.density * math.pi * r_min * r_min * m.thickness
    return math.sqrt(m_min / (m.young * r_max))


def dt_factor_bound(material: Material) -> float:
    """Linear-stability bound of leapfrog on ``dt/sqrt(m_min/kn_max)`` [-].

    Normal mode of two equal discs: omega^2 = 2 kn/m, so dt < 2/omega = sqrt(2) sqrt(m/kn).
    With friction the tangential mode of two rolling discs (1/m_eff = 2/m + 2 r^2/I = 6/m)
    has omega^2 = 6 ks/m = 6 poisson kn/m, giving sqrt(2/(3 poisson)). Without rotation
    (``material.rotation: false``) the tangential mode has 1/m_eff = 2/m, omega^2 = 2 poisson
    kn/m <= 2 kn/m (poisson <= 1): the normal bound sqrt(2) holds.
    """
    stiffest = 2.0
    if material.friction_angle_rad > 0.0:
        stiffest = max(stiffest, (6.0 if material.rotation else 2.0) * material.poisson)
    return 2.0 / math.sqrt(stiffest)


def time_step(case: Case) -> float:
    """The time step dt [time] both engines use."""
    return case.numerics.dt_factor * critical_time_step(case)


def shear_rate(case: Case) -> Optional[float]:
    """Shear rate gdot [1/time] of the shear phase: given, from I, or from the strain per step."""
    s = case.protocol.shear
    if s is None:
        return None
    if case.numerics.strain_per_step is not None:
        return case.numerics.strain_per_step / time_step(case)
    if s.shear_rate is not None:
        return float(s.shear_rate)
    m = case.material
    p0 = case.protocol.pressure
    assert s.inertial_number is not None and p0 is not None  # guaranteed by case_rules.cross_field_problems
    return s.inertial_number / mean_diameter(case) * math.sqrt(p0 / (m.density * m.thickness))


def inertial_number(case: Case) -> Optional[float]:
    """I = gdot D_mean sqrt(rho t / P0) [-] of the shear phase (None without shear or P0)."""
    gdot = shear_rate(case)
    p0 = case.protocol.pressure
    if gdot is None or p0 is None:
        return None
    m = case.material
    return gdot * mean_diameter(case) * math.sqrt(m.density * m.thickness / p0)


def strain_per_step(case: Case) -> Optional[float]:
    """Shear strain per time step gdot*dt [-] (None without shear)."""
    gdot = shear_rate(case)
    return None if gdot is None else gdot * time_step(case)


def stiffness_number(case: Case) -> Optional[float]:
    """kn/P0 of two mean discs, kn = E r_mean [-] (None without P0)."""
    p0 = case.protocol.pressure
    if p0 is None:
        return None
    return case.material.young * 0.5 * mean_diameter(case) / p0


def shear_rate_summary(case: Case) -> Optional[str]:
    """One line saying how gdot, dt and I follow from the case (None without shear)."""
    gdot = shear_rate(case)
    if gdot is None:
        return None
    dt = time_step(case)
    parts = [f"dt = {case.numerics.dt_factor:g} sqrt(m_min/kn_max) = {dt:.4g}"]
    if case.numerics.strain_per_step is not None:
        parts.append(f"gdot = strain_per_step/dt = {gdot:.4g} (derived)")
    else:
        parts.append(f"gdot = {gdot:.4g}")
    i = inertial_number(case)
    if i is not None:
        given = case.protocol.shear.inertial_number is not None and case.numerics.strain_per_step is None
        parts.append(f"I = {i:.3g}" + ("" if given else " (derived)"))
    parts.append(f"strain per step {gdot * dt:.3g}")
    k = stiffness_number(case)
    if k is not None:
        parts.append(f"kn/P0 = {k:.3g}")
    return ", ".join(parts)
