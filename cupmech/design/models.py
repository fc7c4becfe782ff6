"""Frozen, validated design models (pydantic v2, ``extra="forbid"``); all values in SI.

Each numeric field carries its SI unit in ``json_schema_extra["unit"]``; the loader
(:mod:`cupmech.design.loader`) converts the file's unit to it and records the source.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr

__all__ = [
    "Q", "CupDimensions", "CupMaterials", "TriggerParams", "LipParams", "CupDesign",
    "WheelParams", "FixedParams", "MountParams", "GripperDesign", "QuadMass", "QuadGeometry", "QuadLimits",
    "QuadControl", "QuadrotorDesign", "PumpParams", "LineParams", "PneumaticsDesign", "SurfaceContact",
    "SurfaceDesign", "ModelContact", "ModelLip", "ModelLever", "ModelSolver", "ModelParams",
]


def Q(unit: str, **limits):
    """A finite float field in SI ``unit`` with range limits (gt/ge/lt/le)."""
    return Annotated[float, Field(allow_inf_nan=False, json_schema_extra={"unit": unit}, **limits)]


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class _Design(_Section):
    name: str
    _provenance: dict = PrivateAttr(default_factory=dict)
    _path: str | None = PrivateAttr(default=None)

    @property
    def provenance(self) -> dict:
        """``{"section.key": {"value", "unit", "source", "note"}}`` as written in the file."""
        return dict(self._provenance)

    @property
    def path(self) -> str | None:
        return self._path


# ----------------------------------------------------------------------------- SS-Cup
class CupDimensions(_Section):
    D1: Q("m", gt=0, le=0.2)
    D2: Q("m", gt=0, le=0.2)
    d1: Q("m", gt=0, le=0.2)
    d2: Q("m", gt=0, le=0.2)
    L: Q("m", gt=0, le=0.5)
    l1: Q("m", gt=0, le=0.2)
    l2: Q("m", gt=0, le=0.2)
    t1: Q("m", gt=0, le=0.02)
    t2: Q("m", gt=0, le=0.02)
    H: Q("m", gt=0, le=0.2)


class CupMaterials(_Section):
    outer_shore_a: Q("Shore A", gt=0, lt=100)
    trigger_shore_a: Q("Shore A", gt=0, lt=100)
    holder_youngs_modulus: Q("Pa", gt=0, le=1e12)
    rubber_density: Q("kg/m^3", gt=100, le=5000)
    rubber_poisson: Q("1", ge=0, lt=0.5)
    modulus_relation: Literal["gent", "bs903"] = "gent"


class TriggerParams(_Section):
    r_h: Q("m", gt=0, le=0.1)
    r_s: Q("m", gt=0, le=0.1)
    R: Q("m", gt=0, le=0.1)
    r: Q("m", gt=0, le=0.1)
    h_c: Q("m", gt=0, le=0.05)
    neck_length: Q("m", gt=0, le=0.02)
    gap_threshold: Q("m", gt=0, le=0.005)
    stiffness_k: Union[Literal["neck"], Q("N*m/rad", gt=0, le=100.0)] = "neck"
    recess: Q("m", ge=0, le=0.02)
    side_opening_area: Q("m^2", gt=0, le=1e-3)

    @property
    def interference(self) -> float:
        """Preload interference r_h - r_s [m] (>= 0 for a belt that seals at rest)."""
        return self.r_h - self.r_s


class LipParams(_Section):
    root_radius: Q("m", gt=0, le=0.1)
    cone_angle: Q("rad", gt=0, lt=math.pi / 2)
    free_length: Q("m", gt=0, le=0.1)


class CupDesign(_Design):
    dimensions: CupDimensions
    materials: CupMaterials
    trigger: TriggerParams
    lip: LipParams

    # -- derived quantities (computed, never stored) --------------------------------
    @property
    def radius(self) -> float:
        """Mouth radius R = D1/2 [m] (the adhesion radius of Sec. IV-D)."""
        return self.dimensions.D1 / 2.0

    @property
    def mouth_area(self) -> float:
        return math.pi * self.radius**2

    @property
    def E_outer(self) -> float:
        """Young's modulus of the outer-cup silicone [Pa] from Shore A."""
        from cupmech.physics.materials import youngs_modulus_from_shore_a

        return youngs_modulus_from_shore_a(self.materials.outer_shore_a, self.materials.modulus_relation)

    @property
    def E_trigger(self) -> float:
        from cupmech.physics.materials import youngs_modulus_from_shore_a

        return youngs_modulus_from_shore_a(self.materials.trigger_shore_a, self.materials.modulus_relation)

    @property
    def k(self) -> float:
        """Rotational stiffness of the trigger neck [N m/rad] (Eq. 1's k)."""
        t = self.trigger
        if t.stiffness_k == "neck":
            from cupmech.physics.trigger import neck_stiffness

            return neck_stiffness(self.E_trigger, t.r, self.dimensions.t2, t.neck_length)
        return float(t.stiffness_k)

    def eq1_args(self) -> dict:
        """Keyword arguments of :func:`cupmech.activation_force` for this cup."""
        t = self.trigger
        return dict(r_h=t.r_h, r_s=t.r_s, k=self.k, R=t.R, r=t.r, h_c=t.h_c)

    @property
    def activation_force(self) -> float:
        """Eq. (1) at the gap threshold [N]."""
        from cupmech.physics.trigger import activation_force

        return activation_force(self.trigger.gap_threshold, **self.eq1_args())


# ----------------------------------------------------------------------------- grippers
class WheelParams(_Section):
    cups: Annotated[int, Field(ge=1, le=7)]
    alpha_w: Q("rad", ge=0, le=math.pi / 2)
    r_w: Q("m", gt=0, le=0.5)
    travel: Q("rad", ge=0, le=math.pi / 2)
    slider_mass: Q("kg", gt=0, le=1)
    slider_inertia: Q("kg*m^2", gt=0, le=1)
    spring_stiffness: Q("N/m", ge=0, le=1e5)
    spring_lever: Q("m", gt=0, le=0.5)
    chute_damping: Q("N*m*s/rad", ge=0, le=10)
    stop_stiffness: Q("N*m/rad", gt=0, le=1e5)
    chute_friction: Q("1", ge=0, le=2) = 0.0

    @property
    def rotational_stiffness(self) -> float:
        """Return-spring stiffness about the virtual pivot [N m/rad] = 2 k lever^2."""
        return 2.0 * self.spring_stiffness * self.spring_lever**2


class FixedParams(_Section):
    cups: Annotated[int, Field(ge=1, le=7)]
    standoff: Q("m", gt=0, le=0.5)


class MountParams(_Section):
    """Bending compliance of each cup's mount: the cup's holder turns about a hinge on its axis
    against a rotational spring (0 stiffness: rigid, the holder is part of its carrier)."""

    bending_stiffness: Q("N*m/rad", ge=0, le=1e4) = 0.0
    hinge_offset: Q("m", gt=0, le=0.5) = 0.034
    holder_mass: Q("kg", gt=0, le=1) = 0.003
    holder_com_offset: Q("m", ge=0, le=0.5) = 0.010
    holder_inertia: Q("kg*m^2", gt=0, le=1) = 2.9e-7
    damping_ratio: Q("1", ge=0, le=2) = 0.05

    @property
    def compliant(self) -> bool:
        return self.bending_stiffness > 0.0

    @property
    def hinge_inertia(self) -> float:
        """The holder's inertia about its hinge [kg m^2]."""
        d = self.hinge_offset - self.holder_com_offset
        return self.holder_inertia + self.holder_mass * d * d

    @property
    def bending_damping(self) -> float:
        """Viscous damping of the hinge [N m s/rad], ``2 zeta sqrt(k J_hinge)``."""
        return 2.0 * self.damping_ratio * math.sqrt(self.bending_stiffness * self.hinge_inertia)


class GripperDesign(_Design):
    kind: Literal["wheel", "fixed"]
    cup: CupDesign
    wheel: WheelParams | None = None
    fixed: FixedParams | None = None
    mount: MountParams = MountParams()

    def model_post_init(self, __context) -> None:
        from cupmech.errors import CupmechInputError

        if self.kind == "wheel" and self.wheel is None:
            raise CupmechInputError(f"{self.name}: kind = 'wheel' needs a [wheel] section")
        if self.kind == "fixed" and self.fixed is None:
            raise CupmechInputError(f"{self.name}: kind = 'fixed' needs a [fixed] section")

    @property
    def cup_angles(self) -> tuple[float, ...]:
        """Cup axis angles on the wheel relative to the middle cup [rad], symmetric."""
        if self.kind == "fixed":
            return (0.0,)
        n, a = self.wheel.cups, self.wheel.alpha_w
        return tuple((i - (n - 1) / 2.0) * a for i in range(n))


# ----------------------------------------------------------------------------- quadrotor
class QuadMass(_Section):
    system: Q("kg", gt=0, le=100)
    grippers: Q("kg", ge=0, le=100)
    pump: Q("kg", ge=0, le=100)
    inertia_J: Q("kg*m^2", gt=0, le=10)
    gravity: Q("m/s^2", gt=0, le=30)


class QuadGeometry(_Section):
    d_s: Q("m", gt=0, le=2)
    d_l1: Q("m", gt=0, le=2)
    d_l2: Q("m", ge=0, le=2)
    prop_radius: Q("m", gt=0, le=1)
    rotor_height: Q("m", ge=-1, le=1)
    frame_bottom: Q("m", ge=0, le=1)

    def outline(self):
        """Airframe outline points in the body frame (y_q, z_q) [m], for collision checks."""
        import numpy as np

        tip = self.d_s + self.prop_radius
        return np.array([
            [-tip, self.rotor_height], [-self.d_s, self.rotor_height], [-self.d_s, -0.02],
            [-0.04, -self.frame_bottom], [0.04, -self.frame_bottom], [self.d_s, -0.02],
            [self.d_s, self.rotor_height], [tip, self.rotor_height],
        ])


class QuadLimits(_Section):
    F_max: Q("N", gt=0, le=1000)
    z_min: Q("m", ge=-1000, le=1000)
    z_max: Q("m", ge=-1000, le=1000)
    v_min: Q("m/s", ge=-100, le=0)
    v_max: Q("m/s", ge=0, le=100)


class QuadControl(_Section):
    """The vehicle's behaviour during the impact (Sec. IV-B: after T it holds the surface's
    attitude and is stalled once its height stops changing)."""

    #: "attitude_hold" = the collective thrust of Eq. (16) and the attitude loop holding the
    #: surface's attitude until the stall; "cut_at_perch" = constant thrust, no moment, cut at the
    #: perch; geometry/quadrotor.toml
    contact_thrust: Literal["attitude_hold", "cut_at_perch"] = "cut_at_perch"
    #: with the attitude hold, when the vehicle is stalled: "at_rest" = once perched and at rest
    #: for stall_period, "at_perch" = at the perch (geometry/quadrotor.toml)
    stall: Literal["at_rest", "at_perch"] = "at_perch"
    attitude_omega_n: Q("rad/s", gt=0, le=1000) = 25.0
    attitude_zeta: Q("1", gt=0, le=10) = 1.0
    motor_time_constant: Q("s", ge=0, le=1) = 0.03
    stall_period: Q("s", gt=0, le=10) = 0.05


class QuadrotorDesign(_Design):
    mass: QuadMass
    geometry: QuadGeometry
    limits: QuadLimits
    control: QuadControl = QuadControl()

    @property
    def weight(self) -> float:
        return self.mass.system * self.mass.gravity

    @property
    def gripper_weight_share(self) -> float:
        """(grippers + pump) / system mass (Sec. II-C: 11.1 %)."""
        return (self.mass.grippers + self.mass.pump) / self.mass.system


# ----------------------------------------------------------------------------- pneumatics
class PumpParams(_Section):
    nominal_vacuum: Q("Pa", gt=0, le=101325)
    max_vacuum: Q("Pa", gt=0, le=101325)
    free_flow: Q("m^3/s", gt=0, le=1)
    ambient_pressure: Q("Pa", gt=1e4, le=2e5)


class LineParams(_Section):
    plenum_volume: Q("m^3", gt=0, le=0.01)
    temperature: Q("K", gt=150, le=400)
    discharge_coefficient: Q("1", gt=0, le=1)
    leak_discharge_coefficient: Q("1", gt=0, le=1)


class PneumaticsDesign(_Design):
    pump: PumpParams
    line: LineParams


class SurfaceContact(_Section):
    mu: Q("1", ge=0, le=3)
    roughness_gap: Q("m", ge=0, le=1e-3)


class SurfaceDesign(_Design):
    contact: SurfaceContact


# ----------------------------------------------------------------------------- model params
class ModelContact(_Section):
    stiffness: Q("N/m", gt=0, le=1e9)
    damping: Q("N*s/m", ge=0, le=1e6)
    friction_regularisation: Q("m/s", gt=0, le=1)
    airframe_stiffness: Q("N/m", gt=0, le=1e9)
    pad_damping_ratio: Q("1", ge=0, le=2) = 0.15
    holder_stop_depth: Q("m", ge=0, le=0.02) = 0.0
    holder_stop_stiffness_ratio: Q("1", ge=1, le=1e4) = 20.0


class ModelLip(_Section):
    elements: Annotated[int, Field(ge=1, le=64)]
    damping_ratio: Q("1", ge=0, le=2)
    contact_points_per_element: Annotated[int, Field(ge=1, le=2)]


class ModelLever(_Section):
    wall_stiffness_ratio: Q("1", gt=0, le=1e6)
    damping_ratio: Q("1", ge=0, le=2)


class ModelSolver(_Section):
    step_size: Q("s", gt=0, le=1e-2)
    spectral_radius: Q("1", ge=0, le=1)
    end_time: Q("s", gt=0, le=10)
    hold_time: Q("s", gt=0, le=10) = 0.05
    rest_speed: Q("m/s", gt=0, le=10) = 0.1
    #: a perched run that has lost every seal ends once no cup has been sealed for hold_time
    #: continuously (geometry/model.toml)
    seal_loss_end: Literal["continuous"] = "continuous"
    reduced_step_size: Q("s", gt=0, le=1e-2) = 2.0e-4
    #: largest step of the reduced model with compliant cup mounts (geometry/model.toml)
    mount_step_size: Q("s", gt=0, le=1e-2) = 5.0e-5
    #: step of the full (ANCF-lip) impact model (geometry/model.toml); None: step_size
    full_step_size: Q("s", gt=0, le=1e-2) | None = 5.0e-5
    #: where in its step the full model evaluates the lips' follower pressure, as a fraction of
    #: the step ahead of its start (0.5: the middle); geometry/model.toml
    full_pressure_lead: Q("1", ge=0, le=1) = 0.5
    load_predictor: Q("1", ge=0, le=1) = 1.0
    #: Newton method of the reduced model's generalized-alpha steps: full Newton (the Jacobian
    #: every iteration); geometry/model.toml
    reduced_newton: Literal["full"] = "full"
    #: relative residual reduction at which the reduced model's Newton iteration stops
    reduced_newton_tolerance: Q("1", gt=0, le=1e-3) = 1.0e-6
    #: relative residual reduction at which the full model's (modified) Newton iteration stops
    full_newton_tolerance: Q("1", gt=0, le=1e-2) = 1.0e-4
    #: the MD-Gripper's chute end stops in the reduced model: "explicit" (the spring-damper law
    #: of the stops in the pre-step kernel, a plain spring-damper connector in Exudyn);
    #: geometry/model.toml
    reduced_chute_stops: Literal["explicit"] = "explicit"
    #: the reduced model's Newton Jacobian: "no_connector_derivative" (the derivative of the
    #: joints' and connectors' own Jacobians neglected, Exudyn's numericalDifferentiation
    #: .jacobianConnectorDerivative = False; the residual, hence the solution, is exact);
    #: geometry/model.toml
    reduced_jacobian: Literal["no_connector_derivative"] = "no_connector_derivative"

    @property
    def full_step(self) -> float:
        """Step [s] of the full (ANCF-lip) impact model: ``full_step_size``, else ``step_size``."""
        return self.full_step_size or self.step_size


class ModelReducedLip(_Section):
    """The reduced (pseudo-rigid) lip's law (cupmech/model/cup/; geometry/model.toml): the
    full model's ANCF lip tabulated (``table`` in data/), the chamber of the lip section, the
    free lip's swing mode, the aligned cup's edge force at every angle, no friction hysteresis,
    a sealed edge held by the free lip's reach, the aligned pressure length scaled for lips
    steeper than the aligned cup's, free edges leaking at their vacuum-steepened face, and the
    lip section's volume for a pulled cup."""

    law: Literal["ancf_table"] = "ancf_table"
    table: str = "reduced_lip_table.toml"
    chamber_volume: Literal["lip_section"] = "lip_section"
    swing: Literal["ancf_mode"] = "ancf_mode"
    #: where the vacuum share of a lip edge's force acts, as a fraction of the pressure length
    #: inside the edge (0.5: the middle of the uniformly loaded strip; geometry/model.toml)
    pressure_centre: Q("1", ge=0, le=1) = 0.5
    force_by_angle: Literal["aligned"] = "aligned"
    hysteresis: Literal["none"] = "none"
    sealed_edge: Literal["free_reach"] = "free_reach"
    pressure_share: Literal["seal_first_steep"] = "seal_first_steep"
    free_edge_gap: Literal["steepened"] = "steepened"
    chamber_pull: Literal["section"] = "section"


class ModelParams(_Design):
    contact: ModelContact
    lip: ModelLip
    lever: ModelLever
    solver: ModelSolver
    reduced_lip: ModelReducedLip = ModelReducedLip()
