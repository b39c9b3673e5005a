"""Configuration: one typed, validated description of a legsim run.

A run is described by :class:`Config`, loaded in layers: the defaults written
here, then a TOML file, then ``path.to.field=value`` overrides. Every field has
a type, a unit and a default; unknown keys are rejected, and every error names
the full field path, the value given and what is allowed.

Units are SI, angles are radians (gait tables may declare degrees).
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

import tomli_w
from pydantic import AllowInfNan, BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from legsim.errors import ConfigError

__all__ = [
    "Config",
    "load_config",
    "config_from_dict",
    "apply_overrides",
    "config_to_toml",
]


class _Section(BaseModel):
    """Common settings: reject unknown keys, immutable once resolved, every number finite
    (``inf`` and ``nan`` are refused with the field's name) unless the field says otherwise."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True, allow_inf_nan=False)


#: a bound that may be infinite (no saturation): ``inf`` allowed, ``nan`` refused below
Bound = Annotated[float, AllowInfNan(True)]
Interval = tuple[Bound, Bound]


def _check_interval(value: Interval, what: str) -> Interval:
    low, high = value
    if math.isnan(low) or math.isnan(high):
        raise ValueError(f"{what} bounds must be numbers, got {list(value)}")
    if low > high:
        raise ValueError(f"{what} must be [low, high] with low <= high, got {list(value)}")
    return value


# ---------------------------------------------------------------------------
# Robot
# ---------------------------------------------------------------------------

#: the sizes legsim builds (blocks, legs, feet), m: beyond them MuJoCo's inertias are singular
MIN_SIZE, MAX_SIZE = 1e-4, 100.0


class SpineConfig(_Section):
    """Spring-damper of every inter-block universal joint (both axes)."""

    stiffness: float = Field(1000.0, ge=0, description="rotational stiffness, N m/rad")
    damping: float = Field(10.0, ge=0, description="rotational damping, N m s/rad")
    range: Interval | None = Field((-0.5, 0.5), description="hinge limits [low, high] in rad, or omitted for none")

    @field_validator("range")
    @classmethod
    def _range(cls, v: Interval | None) -> Interval | None:
        return None if v is None else _check_interval(v, "range")


class BodyConfig(_Section):
    """The trunk: rigid blocks joined by universal joints.

    ``layout``:
      * ``grid``: the paper's 2 x 2 grid of four blocks; block i carries leg i.
      * ``chain``: ``n_blocks`` blocks in a row along the body axis.
      * ``rigid``: the grid with the blocks welded (the paper's first approach).
    """

    layout: Literal["grid", "chain", "rigid"] = Field("grid", description="block arrangement")
    n_blocks: int = Field(4, ge=1, le=32, description="number of blocks (chain layout only)")
    block_size: tuple[float, float, float] = Field(
        (0.3, 0.2, 0.15), description="block depth (x), width (y), height (z), m (each 0.1 mm to 100 m)"
    )
    density: float = Field(1000.0, gt=0, le=1e5, description="block density, kg/m^3 (at most 1e5: osmium is 2.3e4)")
    spine: SpineConfig = SpineConfig()

    @field_validator("block_size")
    @classmethod
    def _positive(cls, v: tuple[float, float, float]) -> tuple[float, float, float]:
        if min(v) <= 0:
            raise ValueError(f"every block dimension must be > 0 m, got {list(v)}")
        if not (min(v) >= MIN_SIZE and max(v) <= MAX_SIZE):  # (NaN fails too)
            raise ValueError(
                f"every block dimension must be within [{MIN_SIZE:g}, {MAX_SIZE:g}] m (beyond, "
                f"MuJoCo's inertias are singular), got {list(v)}"
            )
        return v


class LegsConfig(_Section):
    """The legs: two solid cylinders each, hip and knee hinges about the lateral axis."""

    n_legs: int = Field(4, ge=2, le=64, description="number of legs (even; grid layout: 4)")
    upper_length: float = Field(0.2, ge=MIN_SIZE, le=MAX_SIZE, description="upper segment length, m")
    lower_length: float = Field(0.2, ge=MIN_SIZE, le=MAX_SIZE, description="lower segment length, m")
    radius: float = Field(0.02, ge=MIN_SIZE, le=MAX_SIZE, description="segment radius, m")
    foot_radius: float = Field(
        0.02,
        ge=MIN_SIZE,
        le=MAX_SIZE,
        description="radius of the foot's contact plate (the Bekker law's plate b and area pi b^2), m",
    )
    density: float = Field(2800.0, gt=0, le=1e5, description="segment density, kg/m^3 (at most 1e5)")
    knee: Literal["forward", "backward"] = Field("forward", description="which way the knee points when the leg bends")
    hip_range: Interval | None = Field(None, description="hip limits [low, high], rad")
    knee_range: Interval | None = Field(None, description="knee limits [low, high], rad")
    armature: float = Field(0.0, ge=0, description="rotor inertia added at each joint, kg m^2")
    dof: Literal[2, 3] = Field(
        2,
        description="joints per leg: 2 (hip flexion, knee) or 3 (hip abduction/adduction "
        "about the body axis, hip flexion, knee); an imported robot's come from "
        "its mapping",
    )
    abduction_range: Interval | None = Field(None, description="3-DOF legs: hip abduction limits [low, high], rad")

    @field_validator("n_legs")
    @classmethod
    def _even(cls, v: int) -> int:
        if v % 2:
            raise ValueError(f"legs come in left/right pairs: n_legs must be even, got {v}")
        return v

    @field_validator("hip_range", "knee_range", "abduction_range")
    @classmethod
    def _range(cls, v: Interval | None) -> Interval | None:
        return None if v is None else _check_interval(v, "range")


class LegMapping(_Section):
    """One leg of an imported robot: its joints and its foot."""

    joints: list[str] = Field(
        ...,
        min_length=2,
        max_length=3,
        description="the file's joint names from hip to knee: [hip flexion, knee] or [hip "
        "abduction, hip flexion, knee]",
    )
    foot: str = Field(
        ...,
        min_length=1,
        description="the file's site or body that is the foot, or a geom (its "
        "far end if it has a fromto, else its centre)",
    )
    foot_offset: tuple[float, float, float] = Field(
        (0.0, 0.0, 0.0), description="the foot's contact point in that site's or body's frame, m"
    )
    hold: list[str] = Field(
        default_factory=list,
        description="the file's other hinge joints of this leg (a fourth joint, an ankle) "
        "that legsim holds at their posture with a spring and damper "
        "(robot.mapping.hold_stiffness, hold_damping); the others stay passive",
    )
    signs: list[Literal[-1, 1]] | None = Field(
        None,
        description="per joint, +1 or -1: the file's angle = sign * legsim's angle + offset (a mirrored leg's "
        "joints turn the other way); omitted: all +1",
    )
    offsets: list[float] | None = Field(
        None,
        description="per joint, rad: the file's angle at legsim's angle 0 (omitted: 0, or the file's posture "
        'with robot.mapping.posture = "file")',
    )

    @model_validator(mode="after")
    def _per_joint(self):
        for name in ("signs", "offsets"):
            v = getattr(self, name)
            if v is not None and len(v) != len(self.joints):
                raise ValueError(f"{name} needs one value per joint ({len(self.joints)}: {self.joints}), got {v}")
        return self


class MappingConfig(_Section):
    """How an imported robot's parts are legsim's: which joints make each leg, which point is its foot."""

    legs: list[LegMapping] = Field(
        default_factory=list,
        description="the legs in legsim's order: pairs from the front, left first (1 front left, 2 front right, 3 ...)",
    )
    base: str | None = Field(None, description="the trunk body; omitted = the body of the file's free joint")
    actuators: Literal["legsim", "file"] = Field(
        "legsim",
        description="legsim: PD actuators with control.* gains; file: the gains and torque limits of the "
        "file's position actuators on the mapped joints (replaced by legsim's with them)",
    )
    masses: dict[str, Annotated[float, Field(gt=0)]] = Field(
        default_factory=dict,
        description="body name -> mass, kg, replacing the file's (the inertia scales with it, "
        "the centre of mass stays): e.g. {trunk = 25.0}; sweepable as "
        "robot.mapping.masses.trunk",
    )
    hold_stiffness: float = Field(600.0, gt=0, description="the held joints' spring, N m/rad")
    hold_damping: float = Field(15.0, ge=0, description="the held joints' damper, N m s/rad")
    posture: Literal["config", "file"] = Field(
        "config",
        description="config: legsim's angle 0 is the file's (plus offsets); file: each mapped joint's "
        "legsim angle 0 is the file's posture, its first keyframe or else the middle of the "
        "joint's range (then gait.posture.hip = 0, knee = 0 stands as the file does)",
    )
    floating_base: bool = Field(
        False,
        description="give the trunk (robot.mapping.base, or the world's only child body) a free joint: most "
        "URDFs and many MJCF files fix their base to the world",
    )


class CompilerConfig(_Section):
    """MuJoCo compiler options for an imported robot's file (``[robot.compiler]``); omitted: the file's own."""

    balanceinertia: bool | None = Field(
        None, description="make inertias that violate the triangle inequality valid (MuJoCo's balanceinertia)"
    )
    inertiafromgeom: Literal["false", "true", "auto"] | None = Field(
        None, description="bodies' inertias from their geoms: true (always), auto (where the file gives none), false"
    )
    boundmass: float | None = Field(None, ge=0, description="the least mass of a body, kg (MuJoCo's boundmass)")
    boundinertia: float | None = Field(None, ge=0, description="the least principal inertia, kg m^2")
    meshdir: str | None = Field(
        None,
        description="directory of the file's meshes, relative to the configuration's "
        "directory (a local copy of a robot collection)",
    )
    texturedir: str | None = Field(
        None, description="directory of the file's textures, relative to the configuration's directory"
    )


class RobotConfig(_Section):
    source: Literal["builtin", "mjcf", "urdf"] = Field(
        "builtin", description="builtin: legsim's robot of body and legs; mjcf or urdf: the robot in file, with mapping"
    )
    file: str | None = Field(None, description="mjcf/urdf: the robot's file, relative to the config's directory")
    body: BodyConfig = BodyConfig()
    legs: LegsConfig = LegsConfig()
    mapping: MappingConfig = MappingConfig()
    compiler: CompilerConfig = CompilerConfig()

    @model_validator(mode="after")
    def _imported(self) -> RobotConfig:
        if self.source == "builtin":
            if self.compiler != CompilerConfig() or self.mapping.floating_base:
                raise ValueError(
                    "robot.compiler and robot.mapping.floating_base are for a robot file: set "
                    'robot.source = "mjcf" or "urdf" with robot.file, or remove them'
                )
            if self.mapping.legs:
                raise ValueError(
                    'robot.mapping: the built-in robot takes no mapping; set robot.source = "mjcf" or '
                    '"urdf" with robot.file, or remove [robot.mapping]'
                )
            return self
        if not self.file:
            raise ValueError(
                f'robot.source = "{self.source}" needs robot.file, the robot\'s {self.source.upper()} file'
            )
        legs = self.mapping.legs
        if not legs or len(legs) % 2:
            raise ValueError(
                f"robot.mapping.legs: an imported robot needs its legs mapped in left/right pairs "
                f"(an even number, at least 2), got {len(legs)}"
            )
        dof = {len(leg.joints) for leg in legs}
        if len(dof) > 1:
            raise ValueError(
                f"robot.mapping.legs: every leg needs the same number of joints, got "
                f"{[len(leg.joints) for leg in legs]}"
            )
        names = [j for leg in legs for j in leg.joints]
        twice = sorted({j for j in names if names.count(j) > 1})
        if twice:
            raise ValueError(f"robot.mapping.legs: joint {twice[0]!r} is mapped to more than one place")
        # the leg count and joints per leg are the mapping's (robot.legs' own values are for the built-in robot)
        return self.model_copy(update={"legs": self.legs.model_copy(update={"n_legs": len(legs), "dof": dof.pop()})})

    @model_validator(mode="after")
    def _layout_legs(self) -> RobotConfig:
        if self.source == "builtin" and self.body.layout in ("grid", "rigid") and self.legs.n_legs != 4:
            raise ValueError(
                f"the {self.body.layout} layout carries exactly 4 legs, got legs.n_legs = "
                f'{self.legs.n_legs}; use body.layout = "chain" for other leg counts'
            )
        return self


# ---------------------------------------------------------------------------
# Ground
# ---------------------------------------------------------------------------


class SoilLaw(_Section):
    """One soil: its law (``law``) and constants; the paper's by default, equations (1) and (2).

    F_t = -K_x (x - x0) - B_x dx/dt on both horizontal axes,
    F_n = -K_y y - B_y (-y)^m dy/dt, with y the foot height (negative inside the soil).
    ``hunt_crossley`` and ``bekker`` replace the normal law (and, for bekker, the tangential
    one); see :mod:`legsim.physics.soil`. ``preset`` sets a real soil's law and constants
    (:data:`legsim.soils.SOIL_PRESETS`); the fields given beside it win.
    """

    @model_validator(mode="before")
    @classmethod
    def _apply_preset(cls, data):
        from legsim.soils import SOIL_PRESETS

        if isinstance(data, dict) and data.get("preset") in SOIL_PRESETS:
            data = {**SOIL_PRESETS[data["preset"]], **data}
        if isinstance(data, dict) and data.get("law") in ("hunt_crossley", "bekker", "rft"):
            # the paper's dampers are there for every law but off unless asked for: Hunt-Crossley
            # has its own, and Janosi's shear replaces the tangential law
            data = {"normal_damping": 0.0, **data}
            if data["law"] in ("bekker", "rft"):
                data = {"tangential_damping": 0.0, **data}
        return data

    tangential_stiffness: float = Field(1.2e6, ge=0, description="K_x, N/m")
    tangential_damping: float = Field(2.0e6, ge=0, description="B_x, N s/m")
    normal_stiffness: float = Field(1.2e6, ge=0, description="K_y, N/m")
    normal_damping: float = Field(2.0e6, ge=0, description="B_y, N s / m^(1+m)")
    normal_exponent: float = Field(0.9, ge=0, description="m, dimensionless")
    tangential_limit: Interval = Field((-math.inf, math.inf), description="saturation of each tangential component, N")
    normal_limit: Interval = Field((0.0, math.inf), description="saturation of the normal force, N")
    friction: float | None = Field(
        None,
        ge=0,
        description="Coulomb bound |F_t| <= mu F_n on the tangential force (the foot slides); omitted = the "
        "paper's unbounded law",
    )
    preset: Literal["firm_ground", "dry_sand", "clay", "snow"] | None = Field(
        None, description="a real soil: its law and constants (see legsim.soils): firm_ground, dry_sand, clay, snow"
    )
    law: Literal["paper", "hunt_crossley", "bekker", "rft"] = Field(
        "paper",
        description="the normal (and tangential) law: paper (eqs. 1-2), hunt_crossley, bekker (Bekker "
        "pressure-sinkage with unloading, Janosi-Hanamoto shear), rft (granular resistive force "
        "theory on the foot's plate)",
    )
    contact_stiffness: float = Field(1.0e8, gt=0, description="hunt_crossley: k, N/m^n")
    contact_exponent: float = Field(1.5, gt=0, description="hunt_crossley: n (1.5: Hertz)")
    restitution: float = Field(
        0.5, ge=0, le=1, description="hunt_crossley: coefficient of restitution e at impact_velocity"
    )
    impact_velocity: float = Field(0.1, gt=0, description="hunt_crossley: the impact speed e is given at, m/s")
    k_c: float = Field(0.99e3, ge=0, description="bekker: cohesive modulus k_c, N/m^(n+1)")
    k_phi: float = Field(1528.43e3, ge=0, description="bekker: frictional modulus k_phi, N/m^(n+2)")
    sinkage_exponent: float = Field(1.1, gt=0, description="bekker: sinkage exponent n")
    unloading_k0: float = Field(0.0, ge=0, description="bekker: unloading slope k_0 in k_u = k_0 + A_u z_max, Pa/m")
    unloading_au: float = Field(5.03e8, ge=0, description="bekker: unloading slope growth A_u, Pa/m^2")
    cohesion: float = Field(1.04e3, ge=0, description="bekker: cohesion c of the Janosi shear, Pa")
    friction_angle: float = Field(28.0, ge=0, lt=90, description="bekker: internal friction angle phi, deg")
    shear_modulus: float = Field(0.025, gt=0, description="bekker: shear deformation modulus K, m")
    rft_zeta: float = Field(
        1.0e6,
        gt=0,
        description="rft: the medium's scaling factor zeta (a horizontal plate's "
        "penetration resistance per depth), N/m^3 (1e6 = 1 N/cm^3)",
    )
    rft_speed: float = Field(
        1e-3,
        gt=0,
        description="rft: speed below which the motion's direction is regularised (towards pressing down), m/s",
    )
    rft_unloading: float = Field(
        5.0e7,
        gt=0,
        description="rft: elastic unloading/reloading slope below the deepest sinkage, Pa/m (at least rft_zeta)",
    )

    paper_dampers: bool = Field(
        False,
        description="hunt_crossley, bekker, rft: also apply the paper's dampers, normal_damping (B_y d^m) "
        "and, for bekker and rft, tangential_damping (B_x); off: they must be 0, so that a law "
        "switched on a file written for the paper's law does not carry its dampers silently",
    )

    @model_validator(mode="after")
    def _dampers_of_their_law(self):
        if self.law == "paper" or self.paper_dampers:
            return self
        extra = [("normal_damping", self.normal_damping)]
        if self.law in ("bekker", "rft"):
            extra.append(("tangential_damping", self.tangential_damping))
        given = [f"{name} = {value:g}" for name, value in extra if value != 0.0]
        if given:
            raise ValueError(
                f"{' and '.join(given)} {'is' if len(given) == 1 else 'are'} the paper law's "
                f"damping, not the {self.law} law's: set {'it' if len(given) == 1 else 'them'} to 0, or paper_dampers = true to apply "
                f"{'it' if len(given) == 1 else 'them'} on top of the {self.law} law"
            )
        return self

    @field_validator("tangential_limit", "normal_limit")
    @classmethod
    def _limit(cls, v: Interval) -> Interval:
        low, high = _check_interval(v, "limit")
        # the contact's box solve needs low < high, and a bound that can be reached
        if not low < high or low == math.inf or high == -math.inf:
            raise ValueError(
                f"a saturation must be [low, high] with low < high, low < inf and high > -inf (the "
                f"force must have room between them), got {list(v)}"
            )
        return v


class SoilRegion(SoilLaw):
    """A patch of the ground plane with a soil of its own (``[[ground.soil.regions]]``): a
    ``rectangle = [x_min, y_min, x_max, y_max]`` or a ``polygon = [[x, y], ...]`` (m)."""

    name: str = Field("", description="a label for the region (its metrics are reported by name)")
    rectangle: tuple[float, float, float, float] | None = Field(None, description="[x_min, y_min, x_max, y_max], m")
    polygon: list[tuple[float, float]] | None = Field(None, description="vertices [[x, y], ...] in order, m")

    @model_validator(mode="after")
    def _shape(self):
        if (self.rectangle is None) == (self.polygon is None):
            raise ValueError("give a region either rectangle = [x_min, y_min, x_max, y_max] or polygon = [[x, y], ...]")
        if self.rectangle is not None:
            x0, y0, x1, y1 = self.rectangle
            if not (x1 > x0 and y1 > y0):
                raise ValueError(
                    f"rectangle must be [x_min, y_min, x_max, y_max] with max > min, got {list(self.rectangle)}"
                )
        else:
            pts = self.polygon
            area = 0.5 * sum(a[0] * b[1] - b[0] * a[1] for a, b in zip(pts, pts[1:] + pts[:1]))
            if len(pts) < 3 or abs(area) < 1e-12:
                raise ValueError(f"polygon needs at least 3 vertices enclosing an area, got {pts}")
        return self

    def vertices(self) -> list[tuple[float, float]]:
        """The region's outline, m."""
        if self.rectangle is not None:
            x0, y0, x1, y1 = self.rectangle
            return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
        return list(self.polygon or [])


class SoilConfig(SoilLaw):
    """The ground's soil (the paper's law), and patches of other soils on it."""

    regions: list[SoilRegion] = Field(
        default_factory=list, description="patches with their own soil; the first region containing a foot applies"
    )

    def region_names(self) -> list[str]:
        """Names of the soil table's rows: the ground's soil, then each region's (its name or "region k")."""
        return ["ground"] + [r.name or f"region {k + 1}" for k, r in enumerate(self.regions)]


TERRAIN_TYPES = ("flat", "slope", "steps", "heightfield", "rough")


class TerrainConfig(_Section):
    """The shape of the ground (``[ground.terrain]``); the soil law acts along its local normal.

    Heights are world z, m; the terrain passes through z = 0 at the origin (slope), starts
    from z = 0 (steps), or is the file's or the noise's heights (heightfield, rough).
    """

    type: Literal["flat", "slope", "steps", "heightfield", "rough"] = Field("flat", description="terrain kind")
    slope_deg: float = Field(10.0, ge=-45, le=45, description="slope: inclination, deg (> 0: uphill along direction)")
    direction_deg: float = Field(
        0.0, ge=-360, le=360, description="slope: direction of ascent in the ground plane, deg from +x towards +y"
    )
    step_height: float = Field(0.03, gt=0, le=0.5, description="steps: rise of each step, m")
    step_width: float = Field(0.3, gt=0.01, le=10, description="steps: run (tread length along x) of each step, m")
    n_steps: int = Field(3, ge=1, le=100, description="steps: steps up, then as many down")
    steps_start: float = Field(0.5, description="steps: x where the first step rises, m")
    landing: float = Field(0.6, ge=0, description="steps: length of the top landing, m")
    face_friction: float | None = Field(
        None,
        ge=0,
        description="steps: a riser's face is hard ground, its Coulomb friction coefficient: a foot in a "
        "face has the soil's law with this bound on its tangential force (it slides down the face); "
        "omitted = the soil's law as on the treads",
    )
    file: str | None = Field(
        None,
        description="heightfield: PNG (grey levels 0..1), NPY or CSV of heights, "
        "relative to the config file; row 0 at the smallest y",
    )
    size: tuple[float, float] = Field((8.0, 3.0), description="heightfield, rough: extent along x and y, m")
    center: tuple[float, float] = Field((2.5, 0.0), description="heightfield, rough: centre of the extent, m")
    height_scale: float = Field(1.0, gt=0, description="heightfield: metres per file unit (PNG: per full grey)")
    amplitude: float = Field(0.01, ge=0, le=0.5, description="rough: RMS height of the noise, m")
    wavelength: float = Field(0.4, gt=0.01, description="rough: longest wavelength of the noise, m")
    octaves: int = Field(3, ge=1, le=8, description="rough: noise octaves (each half the wavelength and amplitude)")
    resolution: float = Field(0.02, gt=0.001, description="rough: grid spacing, m")
    seed: int = Field(0, ge=0, description="rough: random seed")

    @field_validator("size")
    @classmethod
    def _size(cls, v):
        if min(v) <= 0:
            raise ValueError(f"size must be two lengths > 0 (x, y extent, m), got {list(v)}")
        return v

    @model_validator(mode="after")
    def _file_given(self):
        if self.type == "heightfield" and not self.file:
            raise ValueError("type = 'heightfield' needs file = 'heights.png' (or .npy, .csv)")
        if self.type == "rough" and min(self.size) < 2 * self.resolution:
            raise ValueError(
                f"rough: resolution = {self.resolution:g} m gives fewer than 3 grid nodes across the "
                f"size {list(self.size)} m; use a resolution at most {min(self.size) / 2:g} m"
            )
        return self


class GroundConfig(_Section):
    soil: SoilConfig = SoilConfig()
    terrain: TerrainConfig = TerrainConfig()
    friction: float = Field(
        0.8, ge=0, description="Coulomb friction of MuJoCo contacts (body blocks, knees) with the ground"
    )
    contact_timeconst: float = Field(
        0.08,
        gt=0,
        description="time constant of MuJoCo's soft contacts (body blocks, knees) with the ground (solref[0]), s",
    )
    contact_dampratio: float = Field(1.0, gt=0, description="damping ratio of those contacts (solref[1]); 1 = critical")


# ---------------------------------------------------------------------------
# Control
# ---------------------------------------------------------------------------


class GainsConfig(_Section):
    """PID gains of one joint (the paper's Simulink PID block, used as PD)."""

    kp: float = Field(..., ge=0, description="proportional gain, N m/rad")
    kd: float = Field(..., ge=0, description="derivative gain, N m s/rad")
    ki: float = Field(0.0, ge=0, description="integral gain, N m/(rad s)")
    torque_limit: Bound = Field(math.inf, gt=0, description="torque saturation |tau| <= limit, N m (inf: none)")
    derivative_filter: float = Field(
        0.0, ge=0, description="time constant of a first-order filter on the error derivative, s; 0 = none"
    )


class PartialGainsConfig(_Section):
    """Per-joint override: any field left out keeps the joint type's value."""

    kp: float | None = Field(None, ge=0)
    kd: float | None = Field(None, ge=0)
    ki: float | None = Field(None, ge=0)
    torque_limit: Bound | None = Field(None, gt=0)
    derivative_filter: float | None = Field(None, ge=0)


class PostureFeedbackConfig(_Section):
    """Trunk attitude and height feedback (legsim.physics.feedback): each leg's extension from its
    hip's height above the hips' mean (the trunk's tilt) and the trunk's height above the terrain,
    reached by moving the foot along the hip's z axis (offsets to the gait's hip and knee
    references). Off by default: a run without it is unchanged."""

    enabled: bool = Field(False, description="turn the posture feedback on")
    tilt_gain: float = Field(1.0, ge=0, description="extension per m of hip height above the hips' mean, -")
    tilt_rate_gain: float = Field(0.05, ge=0, description="extension per m/s of that height's rate, s")
    tilt_integral_gain: float = Field(5.0, ge=0, description="extension per m s of that height's integral, 1/s")
    height_gain: float = Field(0.5, ge=0, description="extension per m the trunk is below its reference height, -")
    height_rate_gain: float = Field(0.02, ge=0, description="extension per m/s of the trunk's rise, s")
    height_integral_gain: float = Field(2.0, ge=0, description="extension per m s of the height error's integral, 1/s")
    height: float | None = Field(
        None,
        gt=0,
        description="reference trunk height above the terrain, m; omitted = the height at the run's first step",
    )
    max_extension: float = Field(0.05, gt=0, description="bound of each leg's extension, m")
    rate_filter: float = Field(0.01, ge=0, description="time constant of the rates' first-order filter, s")
    lean_gain: float = Field(
        0.0,
        ge=0,
        le=1.5,
        description="how far the feet move to keep the legs along gravity "
        "as the trunk pitches (1: the hip-foot lines vertical; "
        "0: off), -",
    )
    lean_filter: float = Field(
        0.0,
        ge=0,
        description="time constant of the first-order filter of the pitch the lean acts on, s (0: the pitch as measured)",
    )


class ReflexFeedbackConfig(_Section):
    """Contact reflexes (legsim.physics.reflex): a foot planned in stance but not yet on the
    ground reaches lower; a swing foot that touches down early stays at that height; a swing
    foot blocked on its way forward (a riser) lifts and reaches over. Each moves the foot along
    its hip's z axis, as the posture feedback does (the two add up). Off by default."""

    enabled: bool = Field(False, description="turn the contact reflexes on")
    reach_rate: float = Field(
        0.25, gt=0, description="how fast a foot not yet on the ground in stance reaches lower, m/s"
    )
    max_reach: float = Field(
        0.04, gt=0, description="largest reach below (or, after an early touchdown, above) the planned path, m"
    )
    relax_rate: float = Field(0.1, gt=0, description="how fast a reach (in swing) and a lift return to 0, m/s")
    stumble_lift: float = Field(0.03, ge=0, description="how far a swing foot blocked on its way lifts, m")
    stumble_time: float = Field(0.1, ge=0, description="how long the lift is held before it relaxes, s")
    stumble_back: float = Field(
        0.03, ge=0, description="how far a swing foot blocked on its way draws back (out of the face it met), m"
    )
    stumble_rate: float = Field(
        0.0,
        ge=0,
        description="how fast a swing foot's lift grows while it stays blocked, m/s (0: the lift is stumble_lift)",
    )
    max_lift: float = Field(0.1, gt=0, description="largest lift of a blocked foot, m (at least stumble_lift)")
    face_angle_deg: float = Field(
        90.0,
        gt=0,
        le=90,
        description="a touch on a surface steeper than this (its normal "
        "this far from vertical: a riser's face) is a "
        "blocked foot, not a touchdown, deg (90, the "
        "default: never)",
    )


class TimingFeedbackConfig(_Section):
    """Contact-timed phases (legsim.physics.timing): each leg's phase in its periodic gait moves
    with its foot's contact. A stance ends when the foot unloads near its end, and is held while
    the foot still carries load; a swing ends at an early touchdown; in swing the shift returns
    to the gait's own timing. Off by default."""

    enabled: bool = Field(False, description="turn the contact-timed phases on")
    unload_force: float = Field(
        10.0, ge=0, description="a foot in the soil with a normal force below this is unloaded, N"
    )
    unload_window: float = Field(
        0.1, ge=0, lt=1, description="the stance's last part in which an unloading ends it, cycles"
    )
    max_hold: float = Field(0.1, ge=0, description="longest a loaded foot's stance is held past its end, s")
    touchdown_window: float = Field(
        0.5, ge=0, le=1, description="the part of the swing after which a touchdown ends it (0: its start, 1: never)"
    )
    sync_rate: float = Field(4.0, ge=0, description="how fast a leg's shift returns to the gait's timing in swing, 1/s")
    max_shift: float = Field(0.25, gt=0, le=0.5, description="largest shift of a leg's phase either way, cycles")


class AdaptationFeedbackConfig(_Section):
    """Gait adaptation on soft soil (legsim.physics.adaptation): the contact-timed phases' clock
    slowed by the feet's measured sinkage and slip, so each stance lasts longer. Needs
    control.feedback.timing. Off by default."""

    enabled: bool = Field(False, description="turn the soil adaptation on")
    sinkage_ref: float = Field(0.005, ge=0, description="mean sinkage below which the gait keeps its speed, m")
    sinkage_gain: float = Field(20.0, ge=0, description="speed factor lost per m of sinkage above it, 1/m")
    slip_ref: float = Field(0.05, ge=0, description="mean slip speed below which the gait keeps its speed, m/s")
    slip_gain: float = Field(2.0, ge=0, description="speed factor lost per m/s of slip above it, s/m")
    min_speed: float = Field(0.5, gt=0, le=1, description="lowest speed factor, -")
    filter: float = Field(0.2, ge=0, description="time constant of the measurements' first-order filter, s")


class BalanceFeedbackConfig(_Section):
    """Balance (legsim.physics.balance): every foot moved forward or back so that the feet in
    the soil come under the centre of mass along the trunk's heading (a PI law on their offset).
    Off by default."""

    enabled: bool = Field(False, description="turn the balance on")
    gain: float = Field(0.5, ge=0, description="the feet's shift forward per m the centre of mass is ahead of them, -")
    integral_gain: float = Field(1.0, ge=0, description="shift per m s of that offset's integral (clamped), 1/s")
    max_shift: float = Field(0.05, gt=0, description="largest shift of the feet either way, m")
    filter: float = Field(0.05, ge=0, description="time constant of the offset's first-order filter, s")


class LookaheadFeedbackConfig(_Section):
    """Terrain lookahead (legsim.physics.lookahead): each swing foot lifted over the highest
    terrain it sees ahead of it (the terrain's height map, as a depth camera or a map gives it),
    by the rise over its lift-off height and as much again up to a clearance. Moves the foot
    along its hip's z axis, as the posture and reflex terms do (they add up). Off by default."""

    enabled: bool = Field(False, description="turn the terrain lookahead on")
    distance: float = Field(0.15, ge=0, description="how far ahead of a swing foot the terrain is read, m")
    samples: int = Field(8, ge=2, le=64, description="at how many points, evenly spaced from under the foot")
    clearance: float = Field(
        0.02, ge=0, description="the lift over a rise beyond the rise itself (at most the rise), m"
    )
    max_lift: float = Field(0.1, gt=0, description="largest lift, m")
    rate: float = Field(
        2.0,
        gt=0,
        description="how fast the lift follows its target (in swing, and in stance until the foot is in the soil), m/s",
    )
    relax_rate: float = Field(
        0.1,
        gt=0,
        description="how fast the lift returns to 0 in stance once the foot is in the soil, and the shift, m/s",
    )
    edge_margin: float = Field(
        0.03,
        ge=0,
        description="a swing foot within this of a riser ahead (a rise of more than clearance) is moved "
        "forward to land this far beyond its edge, m (0: never)",
    )


class HeadingFeedbackConfig(_Section):
    """Heading (legsim.physics.heading): the trunk turned back to its heading by the strides,
    those on one side shortened and those on the other lengthened about their centres (a PD law
    on the heading's error). Moves the feet along the trunk's x axis, as the balance does (they
    add up). Off by default."""

    enabled: bool = Field(False, description="turn the heading term on")
    gain: float = Field(1.0, ge=0, description="the strides' change per rad of heading error, 1/rad")
    rate_gain: float = Field(0.2, ge=0, description="the strides' change per rad/s of the heading's rate, s/rad")
    max_steer: float = Field(0.3, gt=0, lt=1, description="largest change of a stride either way, as a fraction of it")
    rate_filter: float = Field(0.05, ge=0, description="time constant of the rate's first-order filter, s")
    centre_filter: float = Field(
        1.0, gt=0, description="time constant of the filter whose mean of a planned foot's x is its stride's centre, s"
    )
    target_deg: float | None = Field(
        None, description="the heading to hold, deg from the world's x axis (+ = left); default: the one at the start"
    )


class FeedbackConfig(_Section):
    """The controller layer's feedback terms, each off by default."""

    posture: PostureFeedbackConfig = PostureFeedbackConfig()
    reflex: ReflexFeedbackConfig = ReflexFeedbackConfig()
    timing: TimingFeedbackConfig = TimingFeedbackConfig()
    adaptation: AdaptationFeedbackConfig = AdaptationFeedbackConfig()
    balance: BalanceFeedbackConfig = BalanceFeedbackConfig()
    lookahead: LookaheadFeedbackConfig = LookaheadFeedbackConfig()
    heading: HeadingFeedbackConfig = HeadingFeedbackConfig()


class ControlConfig(_Section):
    feedback: FeedbackConfig = FeedbackConfig()
    abduction: GainsConfig = GainsConfig(kp=600.0, kd=15.0, torque_limit=100.0)
    hip: GainsConfig = GainsConfig(kp=600.0, kd=15.0, torque_limit=100.0)
    knee: GainsConfig = GainsConfig(kp=600.0, kd=15.0, torque_limit=100.0)
    joints: dict[str, PartialGainsConfig] = Field(
        default_factory=dict, description="per-joint overrides, keyed hip_1, knee_3, abd_2, ..."
    )


# ---------------------------------------------------------------------------
# Gait
# ---------------------------------------------------------------------------


class PostureConfig(_Section):
    """Nominal joint angles in legsim's convention (see README), rad."""

    hip: float = Field(0.5, description="hip angle from the downward vertical, rad, + = foot forward")
    abduction: float = Field(0.0, description="3-DOF legs: hip abduction angle, rad, + = foot to the left (+y)")
    knee: float | None = Field(
        None, description="knee angle, rad; omitted = the angle that puts the foot under the hip"
    )


class TrotConfig(_Section):
    """Built-in parametric trot: diagonal pairs (1-4, 2-3) in antiphase."""

    frequency: float = Field(2.0, gt=0, description="stride frequency, Hz")
    duty_factor: float = Field(0.65, gt=0, lt=1, description="fraction of the cycle a foot is in stance")
    hip_amplitude: float = Field(0.13, ge=0, description="hip swing amplitude, rad")
    knee_lift: float = Field(0.2, ge=0, description="extra knee flexion at mid-swing, rad")
    ramp_time: float = Field(1.0, ge=0, description="amplitudes ramp up linearly over this time, s")
    stance: Literal["arc", "flat"] = Field(
        "arc",
        description="arc: the knee held in stance, so the foot swings on an arc about the hip and rises "
        "(u cos a + l cos(a + k)) A^2 / 2 at the stroke's ends (the paper's tables); flat: the "
        "knee follows the hip so the foot stays at its height below the hip (legsim's own legs)",
    )
    touchdown_lead: float = Field(
        0.0,
        ge=0,
        lt=1,
        description="the part of the swing by which the knee's lift ends early, so the foot is back "
        "at its stance height before the stance begins (0: at the swing's end), -",
    )


#: the CPG's gait patterns (their phase lags are legsim.gaits.cpg.PATTERNS)
PATTERN_NAMES = ("walk", "trot", "pace", "bound", "gallop", "tripod", "wave", "ripple")


def _check_pattern(v: str) -> str:
    if v not in PATTERN_NAMES:
        raise ValueError(f"unknown gait pattern {v!r}; valid patterns: {', '.join(PATTERN_NAMES)}")
    return v


class ScheduleEntry(_Section):
    """A gait change during the run: from ``time`` on, run ``pattern``."""

    time: float = Field(..., gt=0, description="when the change starts, s")
    pattern: str = Field(..., description="gait pattern from then on")
    frequency: float | None = Field(
        None, gt=0, description="stride frequency from then on, Hz; omitted = the pattern's preset, else keep"
    )
    duty_factor: float | None = Field(
        None, gt=0, lt=1, description="duty factor from then on; omitted = the pattern's default or gait.cpg's"
    )
    coupling: float | None = Field(
        None, ge=0, description="coupling strength from then on, 1/s; omitted = the pattern's preset, else keep"
    )
    step_length: float | None = Field(
        None, ge=0, description="foot output: step length from then on, m; omitted = the pattern's preset, else keep"
    )
    clearance: float | None = Field(
        None, ge=0, description="foot output: clearance from then on, m; omitted = the pattern's preset, else keep"
    )
    body_height: float | None = Field(
        None, gt=0, description="foot output: body height from then on, m; omitted = the pattern's preset, else keep"
    )
    front_rise: float | None = Field(
        None, description="foot output: front rise from then on, m; omitted = the pattern's preset, else keep"
    )
    foot_offset: float | None = Field(
        None, description="foot output: foot offset from then on, m; omitted = the pattern's preset, else keep"
    )

    @field_validator("pattern")
    @classmethod
    def _pattern(cls, v: str) -> str:
        return _check_pattern(v)


class CPGConfig(_Section):
    """Coupled Hopf oscillators (Righetti-Ijspeert) driving the legs; see legsim.gaits.cpg."""

    pattern: str = Field("trot", description="walk, trot, pace, bound, gallop; for more legs also tripod, wave, ripple")
    frequency: float = Field(2.0, gt=0, description="stride frequency, Hz")
    duty_factor: float | None = Field(
        None, gt=0, lt=1, description="fraction of the cycle in stance; omitted = the pattern's default"
    )
    coupling: float = Field(1.0, ge=0, description="coupling strength k between oscillators, 1/s")
    convergence: float = Field(10.0, gt=0, description="rate alpha of convergence to the limit cycle, 1/s")
    switch_steepness: float = Field(50.0, gt=0, description="steepness b of the stance/swing speed switch")
    output: Literal["joint", "foot"] = Field(
        "foot", description="joint: oscillators drive hip and knee angles; foot: foot paths through IK"
    )
    hip_amplitude: float = Field(0.13, ge=0, description="joint output: hip swing amplitude, rad")
    knee_lift: float = Field(0.2, ge=0, description="joint output: extra knee flexion at mid-swing, rad")
    step_length: float = Field(0.06, ge=0, description="foot output: fore-aft foot travel, m")
    clearance: float = Field(0.07, ge=0, description="foot output: foot lift at mid-swing, m")
    stance_depth: float = Field(
        0.0, ge=0, description="foot output: the stance path dips this far below the stride line at mid-stance, m"
    )
    body_height: float = Field(0.31, gt=0, description="foot output: hip height above the stance foot, m")
    front_rise: float = Field(
        0.0,
        description="foot output: the front hips stand this much higher above their stance feet than the "
        "rear ones (linear over the leg pairs, body_height their mean): a pitch of the trunk, m",
    )
    foot_offset: float = Field(-0.01, description="foot output: foot x ahead of the hip at mid-stride, m")
    stance_width: float = Field(
        0.0,
        description="foot output, 3-DOF legs: every foot this far outward (away from "
        "the body's midline) of where it stands at the leg's zero pose, m",
    )
    ramp_time: float = Field(1.0, ge=0, description="output amplitudes ramp up smoothly over this time, s")
    initial_phases: Literal["pattern", "random"] = Field(
        "pattern", description="oscillators start on the pattern, or at random phases (seeded)"
    )
    seed: int = Field(0, description="seed of the random initial phases")
    feedback: bool = Field(False, description="foot contacts reset or slow the oscillator phases")
    feedback_gain: float = Field(
        50.0, ge=0, description="touchdown in late swing pushes the oscillator into stance at this rate, 1/s"
    )
    feedback_slowdown: float = Field(
        0.5, ge=0, le=1, description="phase speed factor in early stance while the foot has not touched down"
    )
    schedule: list[ScheduleEntry] = Field(
        default_factory=list, description='gait changes, e.g. [{time = 4.0, pattern = "trot"}]'
    )

    @field_validator("pattern")
    @classmethod
    def _pattern(cls, v: str) -> str:
        return _check_pattern(v)

    @model_validator(mode="before")
    @classmethod
    def _commanded_duty(cls, data):
        """A field of the pattern's preset left out is the preset's (legsim.gait_presets), written out;
        a schedule entry's left out is gait.cpg's if that is given, else its own pattern's. A schedule
        entry's other fields left out are its pattern's preset, written out (else gait.cpg's are kept)."""
        from legsim.gait_presets import PATTERN_PRESETS

        if not isinstance(data, dict):
            return data
        given = data.get("duty_factor")
        schedule = []
        for entry in data.get("schedule") or []:  # an entry without one keeps gait.cpg's, else its pattern's
            if isinstance(entry, dict):
                preset = PATTERN_PRESETS.get(entry.get("pattern")) or {}
                entry = {**{k: v for k, v in preset.items() if k != "duty_factor"}, **entry}
                if entry.get("duty_factor") is None:
                    entry["duty_factor"] = given if given is not None else preset.get("duty_factor")
            schedule.append(entry)
        data = {**data, "schedule": schedule} if "schedule" in data else dict(data)
        preset = PATTERN_PRESETS.get(data.get("pattern", "trot")) or {}
        for key, value in preset.items():  # (also when built from Python: CPGConfig(pattern="bound"))
            if data.get(key) is None:
                data[key] = value
        return data

    @field_validator("schedule")
    @classmethod
    def _increasing(cls, v: list[ScheduleEntry]) -> list[ScheduleEntry]:
        times = [e.time for e in v]
        if any(b <= a for a, b in zip(times, times[1:])):
            raise ValueError(f"schedule times must increase, got {times}")
        return v


class TableConfig(_Section):
    """Joint reference tables read from a file, as in the paper."""

    file: str = Field(..., description="CSV, .npz or .mat file, relative to the config file")
    units: Literal["rad", "deg"] = Field("rad", description="unit of the angle columns")
    convention: Literal["legsim", "paper"] = Field("legsim", description="angle convention of the table (see README)")
    copy_legs: dict[str, str] = Field(
        default_factory=dict, description='leg copied from another, e.g. {leg_4 = "leg_1"}'
    )
    repeat: bool = Field(False, description="the table is one cycle: repeat it")
    interpolation: Literal["linear", "pchip"] = Field("linear", description="between samples")
    time_scale: float = Field(1.0, gt=0, description="multiply the time column by this")


class GaitConfig(_Section):
    type: Literal["trot", "stand", "table", "cpg"] = Field("trot", description="where references come from")
    posture: PostureConfig = PostureConfig()
    trot: TrotConfig = TrotConfig()
    cpg: CPGConfig = CPGConfig()
    table: TableConfig | None = None

    @model_validator(mode="after")
    def _table_given(self) -> GaitConfig:
        if self.type == "table" and self.table is None:
            raise ValueError('gait.type = "table" needs a [gait.table] section with at least `file`')
        return self


# ---------------------------------------------------------------------------
# Simulation
# ---------------------------------------------------------------------------


#: the most physics steps a run may take (1e9 steps of ~40 us: about 11 hours)
MAX_STEPS = 1e9


class SimulationConfig(_Section):
    timestep: float = Field(
        0.0005,
        ge=1e-6,
        le=0.05,
        description="physics time step, s (0.5 ms: the paper figures within 1 % of the small-step limit)",
    )
    duration: float = Field(7.0, gt=0, description="simulated time, s")
    record_interval: float = Field(0.002, gt=0, description="time between recorded samples, s")
    integrator: Literal["auto", "discrete", "implicitfast", "implicit", "euler"] = Field(
        "auto",
        description="MuJoCo integrator; auto: implicitfast with the stiffnesses folded into the dampers while "
        "MuJoCo has no constraint (contact, joint limit), discrete otherwise; discrete and "
        "implicitfast integrate the soil damping implicitly",
    )
    contact_guess: Literal["start", "extrapolated"] = Field(
        "start",
        description="the soil contact's first guess of each step: the law at the feet's start-of-step "
        "velocities, or at those velocities extrapolated by the last step's change (fewer re-steps on "
        "nonlinear laws and Coulomb bounds; every accepted step obeys the law to the same tolerances)",
    )
    initial_clearance: float = Field(0.0, ge=0, description="height of the lowest foot above the ground at t = 0, m")
    gravity: float = Field(9.81, ge=0, description="gravitational acceleration, m/s^2")
    ground: bool = Field(True, description="false removes the ground (soil and plane): free fall")
    progress: bool = Field(True, description="show a progress bar on the terminal")
    resolution_check: bool = Field(
        True,
        description="refuse a soil the step cannot resolve (status unresolved); false runs it anyway and "
        "records soil_step_resolution in the summary",
    )

    @model_validator(mode="after")
    def _rates_divide(self) -> SimulationConfig:
        if self.record_interval > self.duration * (1 + 1e-9):
            raise ValueError(
                f"record_interval ({self.record_interval:g} s) must not exceed duration "
                f"({self.duration:g} s): a run records at least one interval"
            )
        ratio = self.record_interval / self.timestep
        if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
            raise ValueError(
                f"record_interval ({self.record_interval} s) must be a whole multiple of timestep ({self.timestep} s)"
            )
        samples = self.duration / self.record_interval
        if abs(samples - round(samples)) > 1e-6 * max(1.0, samples):
            whole = max(1, math.floor(samples + 1e-9)) * self.record_interval
            raise ValueError(
                f"duration ({self.duration} s) must be a whole number of record_interval ({self.record_interval} s), "
                f"so that the run ends where it says; use duration = {whole:g} or {whole + self.record_interval:g}"
            )
        steps = self.duration / self.timestep
        if steps > MAX_STEPS:
            raise ValueError(
                f"duration / timestep = {steps:.3g} steps is more than {MAX_STEPS:.0e}: "
                "use a larger timestep or a shorter duration"
            )
        return self


class FallConfig(_Section):
    """When the robot counts as fallen."""

    min_height: float = Field(0.12, ge=0, description="fallen when the trunk centre is lower, m")
    max_tilt: float = Field(1.0, gt=0, le=math.pi, description="fallen when block 1 tilts more than this, rad")
    stop_after: float = Field(0.5, ge=0, description="keep simulating this long after a fall, s")


class Config(_Section):
    """A complete, validated legsim run description (immutable)."""

    name: str = Field("legsim run", description="free text, copied to the results")
    robot: RobotConfig = RobotConfig()
    ground: GroundConfig = GroundConfig()
    control: ControlConfig = ControlConfig()
    gait: GaitConfig = GaitConfig()
    simulation: SimulationConfig = SimulationConfig()
    fall: FallConfig = FallConfig()
    base_dir: str = Field(".", description="directory relative paths resolve from (set by the loader)")

    def resolve_path(self, path: str) -> Path:
        """A path from the config, resolved against the config file's directory."""
        p = Path(path).expanduser()
        return p if p.is_absolute() else Path(self.base_dir) / p


# ---------------------------------------------------------------------------
# Loading
# ---------------------------------------------------------------------------


def _format_validation_error(err: ValidationError, source: str) -> str:
    lines = [f"invalid configuration ({source}):"]
    for e in err.errors():
        path = ".".join(str(p) for p in e["loc"])
        msg = e["msg"]
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, ") :]
        if e["type"] == "extra_forbidden":
            parent = e["loc"][:-1]
            msg = f"unknown field; {_valid_keys(parent)}"
        given = e.get("input")
        # (a whole section's check names its own values)
        shown = "" if e["type"] in ("extra_forbidden", "missing") or isinstance(given, dict) else f" (got {given!r})"
        lines.append(f"  {path or '<root>'}: {msg}{shown}")
    return "\n".join(lines)


def _valid_keys(parent: tuple) -> str:
    model: Any = Config
    for key in parent:
        field = getattr(model, "model_fields", {}).get(key)
        if field is None:
            return "see the README for valid fields"
        ann = field.annotation
        args = getattr(ann, "__args__", ())
        candidates = [ann, *args]
        model = next((c for c in candidates if isinstance(c, type) and issubclass(c, BaseModel)), None)
        if model is None:
            return "see the README for valid fields"
    return "valid fields: " + ", ".join(model.model_fields)


def config_from_dict(data: dict[str, Any], source: str = "<dict>") -> Config:
    """Validate a nested dict (as parsed from TOML) into a :class:`Config`.

    Raises:
        ConfigError: naming each invalid field path, its value and what is allowed.
    """
    try:
        return Config.model_validate(data)
    except ValidationError as err:
        raise ConfigError(_format_validation_error(err, source)) from None


def _parse_value(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text  # a bare word: treat as a string (e.g. gait.type=stand)


def _override_keys(item: str, path: str) -> list:
    """The keys of an override's path: field names, and ``[k]`` list indices after a name."""
    import re

    keys: list = []
    for part in path.strip().split("."):
        m = re.fullmatch(r"\s*([^\[\]]*?)\s*((?:\[\s*-?\d+\s*\])*)\s*", part)
        if m is None or not m.group(1):
            raise ConfigError(f"override {item!r}: empty or malformed field name in path {path!r}")
        keys.append(m.group(1))
        keys.extend(int(x) for x in re.findall(r"-?\d+", m.group(2)))
    return keys


def apply_overrides(data: dict[str, Any], overrides: list[str] | tuple[str, ...]) -> dict[str, Any]:
    """Apply ``path.to.field=value`` overrides to a nested dict (returns a new dict); a list's item
    is ``name[k]`` (``robot.mapping.legs[0].foot=fl_toe``).

    Values are parsed as TOML (``1e6``, ``[0, inf]``, ``true``, ``"text"``); a bare
    word is a string.

    Raises:
        ConfigError: if an override is not of the form ``path=value``.
    """
    import copy

    out = copy.deepcopy(data)
    # a preset (or a CPG pattern, which selects its preset) first, so that a field set beside
    # it wins whatever the order
    overrides = sorted(
        overrides, key=lambda item: not item.split("=", 1)[0].strip().endswith((".preset", "cpg.pattern"))
    )
    for item in overrides:
        if "=" not in item:
            raise ConfigError(f"override {item!r} must look like path.to.field=value")
        path, text = item.split("=", 1)
        keys = _override_keys(item, path)
        node: dict[str, Any] | list[Any] = out
        for k in keys[:-1]:
            if isinstance(k, int):  # an item of a list (robot.mapping.legs[0].foot)
                if not isinstance(node, list) or not -len(node) <= k < len(node):
                    size = len(node) if isinstance(node, list) else 0
                    raise ConfigError(f"override {item!r}: index [{k}] is outside the list's {size} items")
                node = node[k]
                continue
            child = node.get(k) if isinstance(node, dict) else None
            if child is None:
                child = node[k] = {}
            elif not isinstance(child, (dict, list)):
                raise ConfigError(f"override {item!r}: {k!r} is a value, not a section")
            node = child
        if isinstance(keys[-1], int) or not isinstance(node, dict):
            raise ConfigError(f"override {item!r}: give a field of the list item, e.g. {path}.name=value")
        node[keys[-1]] = _parse_value(text.strip())
        if keys[-1] == "preset":
            _expand_preset(node, force=True)
        elif keys[-2:] == ["cpg", "pattern"]:
            _expand_pattern(node, force=True)
    return out


def _expand_pattern(section: dict, force: bool = False) -> None:
    """Set a ``[gait.cpg]`` section's fields from its pattern's preset (all if ``force``, else the missing)."""
    from legsim.gait_presets import PATTERN_PRESETS

    for key, value in PATTERN_PRESETS.get(section.get("pattern", "trot"), {}).items():
        if key == "duty_factor":  # resolved by CPGConfig (with the schedule's): here only forgotten if forced
            if force:
                section[key] = None
        elif force or section.get(key) is None:
            section[key] = value


def _expand_preset(section: dict, force: bool = False) -> None:
    """Set a soil section's constants from its ``preset`` (all of them if ``force``, else only
    those the section does not give)."""
    from legsim.soils import SOIL_PRESETS

    values = SOIL_PRESETS.get(str(section.get("preset")))
    if values is None:
        return
    for key, value in values.items():
        if force or key not in section:
            section[key] = value


def load_config(path: str | Path | None = None, overrides: list[str] | tuple[str, ...] = ()) -> Config:
    """Load a configuration: defaults, then the TOML file, then overrides.

    Args:
        path: TOML file, or None for the defaults only.
        overrides: ``path.to.field=value`` strings applied after the file.

    Raises:
        ConfigError: unreadable file, TOML syntax error or invalid field.
    """
    data: dict[str, Any] = {}
    source = "defaults"
    defaults = _plain(Config().model_dump(mode="python"))
    defaults.pop("base_dir")
    _expand_pattern(defaults["gait"]["cpg"], force=True)  # the default pattern's preset (a file's picks its own)
    defaults["gait"]["cpg"].pop("duty_factor")  # (resolved by CPGConfig)
    for key in ("normal_damping", "tangential_damping"):  # (each law has its own default: SoilLaw)
        defaults["ground"]["soil"].pop(key)
    base = Path.cwd()
    if path is not None:
        from legsim.inputs import CONFIG_BYTES, check_input_file

        p = Path(path)
        source = str(p)
        if not p.exists():
            raise ConfigError(f"configuration file not found: {p}")
        if p.is_dir():
            raise ConfigError(f"{p} is a directory; give a TOML configuration file")
        check_input_file(p, "the configuration", CONFIG_BYTES, ConfigError)
        try:
            data = tomllib.loads(p.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ConfigError(f"configuration file not found: {p}") from None
        except RecursionError:
            raise ConfigError(f"{p}: its tables or arrays are nested too deeply to be a configuration") from None
        except UnicodeDecodeError:
            raise ConfigError(f"{p}: not a text file (not UTF-8); give a TOML configuration file") from None
        except OSError as e:
            raise ConfigError(f"cannot read the configuration {p}: {e.strerror or e}") from None
        except tomllib.TOMLDecodeError as e:
            raise ConfigError(f"{p}: not valid TOML: {e}") from None
        base = p.resolve().parent
        if "base_dir" in data:
            raise ConfigError(f"{p}: base_dir is set by the loader, remove it from the file")
        soil = (data.get("ground") or {}).get("soil")
        if isinstance(soil, dict):  # the file's preset, before the defaults fill the fields it leaves out
            _expand_preset(soil)
        cpg = (data.get("gait") or {}).get("cpg")
        if isinstance(cpg, dict):  # the same for its CPG pattern
            _expand_pattern(cpg)
    data = apply_overrides(_merge(defaults, data), overrides)
    data.setdefault("base_dir", str(base))
    if overrides:
        source += " with overrides " + " ".join(overrides)
    return config_from_dict(data, source)


def _merge(base: dict[str, Any], top: dict[str, Any]) -> dict[str, Any]:
    """``top`` over ``base``, recursively for sections (tables in TOML)."""
    out = dict(base)
    for k, v in top.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = v
    return out


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items() if v is not None}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def config_to_toml(config: Config) -> str:
    """The resolved configuration as TOML text (every field, defaults included)."""
    data = _plain(config.model_dump(mode="python"))
    data.pop("base_dir", None)
    table = data.get("gait", {}).get("table")
    if table is not None:  # keep the written config runnable from anywhere
        table["file"] = str(config.resolve_path(table["file"]).resolve())
    if config.robot.file is not None:
        data["robot"]["file"] = str(config.resolve_path(config.robot.file).resolve())
    return "# resolved legsim configuration: every field, defaults included\n" + tomli_w.dumps(data)
