"""Scenarios: platform + motion + obstructions + sensor settings + rig, read from TOML.

``load_scenario("default")`` reads ``config/scenarios/default.toml``; a path works too. A
scenario file (every table optional except ``platform`` and ``[motion]``)::

    name = "jonswap"
    description = "…"
    platform = "jacket"               # config/platforms/NAME.toml, a path, or an inline table
    platform_offset_m = [0, 0, 0]     # shift the platform in L, m
    duration_s = 60.0                 # default for `lru simulate` without --duration
    start_time_s = 0.0                # clock time of the first scan, s

    [motion]                          # type = static | sines | sled | jonswap | measured
    type = "jonswap"
    hs_m = 2.0
    tz_s = 5.5

    [rig.scanners.vertical]           # overrides of types.default_rig(), per sensor
    time_offset_s = 0.012             # this scanner's first scan after start_time_s, s
    [rig.scanners.vertical.lms511]    # per-scanner overrides of [lms511]
    resolution_deg = 0.25

    [lms511]                          # config.sim.SimLms511Config fields
    [imu]                             # config.sim.SimBno055Config fields

    [[obstructions]]                  # type = person | crane_block | hide
    type = "hide"
    primitives = ["landing_tube_left"]
    start_s = 10.0                    # times relative to start_time_s, s
    end_s = 18.0

Every problem raises :class:`ScenarioError` naming the file and the key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import numpy as np
import tomli_w
from pydantic import Field, field_validator, model_validator

from ..config._base import StrictModel
from ..config.sim import SimBno055Config, SimConfig, SimLms511Config
from ..types import Mount, Rig, default_rig
from . import motions as mo
from ._toml import CONFIG_DIR, read_toml, resolve, validate
from .errors import ScenarioError
from .obstructions import HiddenLandmark, MovingBox, Obstructions, WalkingPerson
from .platforms import Platform, PlatformSpec, load_platform, platform_from_spec

Vector3 = tuple[float, float, float]
DofName = Literal["surge", "sway", "heave", "roll", "pitch", "yaw"]
DEFAULT_SEAPATH_FILE = "../shared/data/ship_motion/NBP1406_seap-2014-08-01.txt"


# --- motion specs ----------------------------------------------------------------------------


class SineSpec(StrictModel):
    dof: DofName = Field(description="Degree of freedom.")
    amplitude: float = Field(description="Peak amplitude, m or degrees.")
    frequency_hz: float = Field(ge=0.0, le=5.0, description="Frequency, Hz.")
    phase_deg: float = Field(0.0, description="Phase, degrees.")
    shape: Literal["sine", "cosine"] = "sine"


class StaticMotionSpec(StrictModel):
    type: Literal["static"]


class SinesMotionSpec(StrictModel):
    type: Literal["sines"]
    preset: Literal["table_6_1"] | None = Field(None, description="Start from a thesis table.")
    components: list[SineSpec] = Field(default_factory=list, description="Extra sine terms.")


class SledMotionSpec(StrictModel):
    type: Literal["sled"]
    name: str = Field(description="Table 6.2 motion: ss1, s1, ss2, s2, ss3, s3, ss4 or s4.")

    @field_validator("name")
    @classmethod
    def _known(cls, v: str) -> str:
        key = v.replace(" ", "").lower()
        if key not in mo.SLED_MOTIONS:
            raise ValueError(f"unknown sled motion {v!r}; use one of {', '.join(mo.SLED_MOTIONS)}")
        return key


class SteadyDriftSpec(StrictModel):
    """A steady drift on top of the sea (e.g. a vessel drifting off its station)."""

    velocity_m_s: tuple[float, float] = Field(
        (0.0, 0.0), description="Surge and sway velocity in the world frame (≈ L), m/s."
    )
    yaw_rate_deg_s: float = Field(0.0, ge=-5.0, le=5.0, description="Yaw rate, °/s.")
    start_s: float = Field(0.0, ge=0.0, description="Drift starts this long after the start, s.")
    ramp_s: float = Field(5.0, gt=0.0, le=600.0, description="Time to reach full speed, s.")

    @field_validator("velocity_m_s")
    @classmethod
    def _bounded(cls, v: tuple[float, float]) -> tuple[float, float]:
        if not all(math.isfinite(c) and abs(c) <= 2.0 for c in v):
            raise ValueError("velocity_m_s components must be finite and within ±2 m/s")
        return v


class SeaGrowthSpec(StrictModel):
    """The sea's Hs goes from the motion's hs_m to hs_end_m between start_s and end_s."""

    hs_end_m: float = Field(gt=0.0, le=6.0, description="Significant wave height at the end, m.")
    start_s: float = Field(0.0, ge=0.0, description="Growth starts, s after the start.")
    end_s: float = Field(gt=0.0, description="Growth ends, s after the start.")

    @model_validator(mode="after")
    def _order(self) -> "SeaGrowthSpec":
        if self.end_s <= self.start_s:
            raise ValueError("end_s must exceed start_s")
        return self


class JonswapMotionSpec(StrictModel):
    type: Literal["jonswap"]
    hs_m: float = Field(2.0, gt=0.0, le=4.0, description="Significant wave height, m.")
    tz_s: float = Field(5.5, gt=2.0, le=15.0, description="Zero up-crossing period, s.")
    gamma: float = Field(3.3, ge=1.0, le=7.0, description="JONSWAP peak enhancement.")
    components: int = Field(120, ge=10, le=2000, description="Wave components.")
    scale: dict[DofName, float] = Field(
        default_factory=dict, description="Per-DoF amplitude multipliers (default 1)."
    )
    drift: bool = Field(True, description="Add the slow wander of a vessel without DP.")
    drift_speed_m_s: float = Field(0.02, ge=0.0, le=0.5, description="RMS drift speed, m/s.")
    drift_yaw_rate_deg_s: float = Field(0.02, ge=0.0, le=1.0, description="RMS yaw drift, °/s.")
    seed: int | None = Field(None, ge=0, description="Fixes the sea; None = the run's seed.")
    heave_response: Literal["vessel", "surface"] = Field(
        "vessel",
        description="'surface': heave is the wave elevation (4σ = Hs, peak = Tp) instead of "
        "the 50 m vessel's response.",
    )
    steady: SteadyDriftSpec | None = Field(None, description="A steady drift on top.")
    growth: SeaGrowthSpec | None = Field(None, description="The sea grows (or calms) over time.")


class MeasuredMotionSpec(StrictModel):
    type: Literal["measured"]
    file: str = Field(DEFAULT_SEAPATH_FILE, description="Seapath log with $PSXN,23 sentences.")
    start_s: float = Field(0.0, ge=0.0, description="Offset into the file, s.")
    roll_scale: float = Field(1.0, ge=0.0, le=10.0)
    pitch_scale: float = Field(1.0, ge=0.0, le=10.0)
    heave_scale: float = Field(1.0, ge=0.0, le=10.0)
    yaw_scale: float = Field(0.0, ge=0.0, le=10.0, description="Heading changes into yaw.")
    heave_sign: Literal[-1, 1] = Field(-1, description="-1: the file's heave is positive down.")


MotionSpec = Annotated[
    Union[
        StaticMotionSpec, SinesMotionSpec, SledMotionSpec, JonswapMotionSpec, MeasuredMotionSpec
    ],
    Field(discriminator="type"),
]


# --- rig and obstructions ------------------------------------------------------------------


class MountSpec(StrictModel):
    position_m: Vector3 | None = Field(None, description="Position in B, m (default: rig).")
    rpy_deg: Vector3 | None = Field(None, description="Roll, pitch, yaw in B, ° (default: rig).")
    model: str | None = None


class ScannerSpec(MountSpec):
    time_offset_s: float = Field(
        0.0, ge=0.0, le=1.0, description="First scan after the scenario start, s."
    )
    lms511: dict[str, Any] = Field(default_factory=dict, description="Overrides of [lms511].")


class RigSpec(StrictModel):
    scanners: dict[str, ScannerSpec] = Field(default_factory=dict)
    imus: dict[str, MountSpec] = Field(default_factory=dict)
    only_listed: bool = Field(
        False, description="Use only the sensors listed here instead of the default rig plus them."
    )


class PersonSpec(StrictModel):
    type: Literal["person"]
    name: str = "person"
    path_xy_m: list[tuple[float, float]] = Field(min_length=2, description="Walk waypoints, m.")
    floor_z_m: float = Field(description="Floor height in L, m.")
    speed_m_s: float = Field(1.2, gt=0.0, le=5.0)
    start_s: float = Field(0.0, ge=0.0)
    end_s: float | None = Field(None, description="Leaves at this time (None = stays).")

    @field_validator("path_xy_m")
    @classmethod
    def _moves(cls, v: list[tuple[float, float]]) -> list[tuple[float, float]]:
        if any(math.dist(a, b) < 1e-6 for a, b in zip(v, v[1:])):
            raise ValueError("consecutive waypoints must differ")
        return v


class CraneSpec(StrictModel):
    type: Literal["crane_block"]
    name: str = "crane_block"
    waypoints: list[tuple[float, float, float, float]] = Field(
        min_length=2, description="[t s, x, y, z m] rows with increasing t."
    )
    size_m: Vector3 = (1.0, 1.0, 1.4)
    wire_top_z_m: float | None = 20.0

    @field_validator("waypoints")
    @classmethod
    def _increasing(cls, v: list[tuple[float, float, float, float]]):
        if any(b[0] <= a[0] for a, b in zip(v, v[1:])):
            raise ValueError("waypoint times must increase")
        return v


class HideSpec(StrictModel):
    type: Literal["hide"]
    primitives: list[str] = Field(min_length=1, description="Platform primitive names.")
    start_s: float = Field(ge=0.0)
    end_s: float

    @model_validator(mode="after")
    def _order(self) -> "HideSpec":
        if self.end_s <= self.start_s:
            raise ValueError("end_s must exceed start_s")
        return self


ObstructionSpec = Annotated[Union[PersonSpec, CraneSpec, HideSpec], Field(discriminator="type")]


class ScenarioSpec(StrictModel):
    name: str = ""
    description: str = ""
    platform: str | dict[str, Any] = Field(
        description="Platform name (config/platforms), TOML path, or an inline platform table."
    )
    platform_offset_m: Vector3 = (0.0, 0.0, 0.0)
    duration_s: float = Field(60.0, gt=0.0, le=3600.0)
    start_time_s: float = Field(0.0, ge=0.0)
    motion: MotionSpec
    rig: RigSpec = RigSpec()
    lms511: dict[str, Any] = Field(default_factory=dict)
    imu: dict[str, Any] = Field(default_factory=dict)
    obstructions: list[ObstructionSpec] = Field(default_factory=list)


# --- the resolved scenario --------------------------------------------------------------------


@dataclass(frozen=True)
class ScannerSettings:
    cfg: SimLms511Config
    time_offset_s: float


@dataclass(frozen=True)
class Scenario:
    """Everything :func:`lru_core.sim.simulator.simulate` needs, validated."""

    name: str
    description: str
    platform: Platform
    motion: (
        JonswapMotionSpec | SinesMotionSpec | SledMotionSpec | MeasuredMotionSpec | StaticMotionSpec
    )
    rig: Rig
    scanners: dict[str, ScannerSettings]
    imu: SimBno055Config
    obstructions: Obstructions
    duration_s: float
    start_time_s: float
    sim: SimConfig
    base_dir: Path
    """Folder against which relative file names (motion logs) resolve."""
    source_toml: str
    """The scenario as TOML (stored in recordings' meta)."""

    def build_motion(self, rng: np.random.Generator) -> mo.Motion:
        """The absolute-clock motion; ``rng`` seeds random seas (time 0 = ``start_time_s``)."""
        spec = self.motion
        if isinstance(spec, StaticMotionSpec):
            base: mo.Motion = mo.static_motion()
        elif isinstance(spec, SinesMotionSpec):
            comps = [mo.SineComponent(**c.model_dump()) for c in spec.components]
            base = mo.sines(comps)
            if spec.preset == "table_6_1":
                base = mo.table_6_1_motion() + base
        elif isinstance(spec, SledMotionSpec):
            base = mo.sled_motion(spec.name)
        elif isinstance(spec, JonswapMotionSpec):
            sea_rng = np.random.default_rng(spec.seed) if spec.seed is not None else rng
            base = mo.jonswap_motion(
                sea_rng,
                spec.hs_m,
                spec.tz_s,
                spec.gamma,
                spec.components,
                scale=dict(spec.scale),
                heave_response=spec.heave_response,
            )
            drift = (
                mo.drift_motion(sea_rng, spec.drift_speed_m_s, spec.drift_yaw_rate_deg_s)
                if spec.drift
                else None
            )
            if spec.growth is None and spec.steady is None:
                base = base + drift if drift is not None else base
            else:
                parts: list[mo.Motion] = [base]
                if spec.growth is not None:
                    g = spec.growth
                    parts = [mo.GrowingMotion(base, g.start_s, g.end_s, 1.0, g.hs_end_m / spec.hs_m)]
                if drift is not None:
                    parts.append(drift)
                if spec.steady is not None:
                    d = spec.steady
                    parts.append(
                        mo.SteadyDrift(
                            np.array([*d.velocity_m_s, 0.0]),
                            math.radians(d.yaw_rate_deg_s),
                            d.start_s,
                            d.ramp_s,
                        )
                    )
                base = mo.SumMotion(tuple(parts))
        else:
            base = mo.measured_motion(
                self._data_file(spec.file),
                spec.start_s,
                spec.roll_scale,
                spec.pitch_scale,
                spec.heave_scale,
                spec.yaw_scale,
                float(spec.heave_sign),
            )
        return _Delayed(base, self.start_time_s)

    def _data_file(self, name: str) -> Path:
        p = Path(name)
        for candidate in (p, self.base_dir / p, CONFIG_DIR.parent / p):
            if candidate.is_file():
                return candidate
        raise ScenarioError(f"scenario {self.name}: motion.file {name} not found")


@dataclass(frozen=True)
class _Delayed:
    """A motion whose own time 0 is at clock time ``t0``."""

    motion: mo.Motion
    t0: float

    def state(self, t):
        return self.motion.state(np.asarray(t, dtype=float) - self.t0)


def _rig(spec: RigSpec, lms_base: dict[str, Any], source: str):
    base = default_rig()
    scanners: dict[str, Mount] = {} if spec.only_listed else dict(base.scanners)
    imus: dict[str, Mount] = {} if spec.only_listed else dict(base.imus)

    def merged(old: Mount | None, new: MountSpec, model: str) -> Mount:
        old = old or Mount(model=model)
        return Mount(
            position=np.asarray(new.position_m, float) if new.position_m else old.position,
            rpy=np.deg2rad(np.asarray(new.rpy_deg, float)) if new.rpy_deg else old.rpy,
            model=new.model or old.model or model,
        )

    settings: dict[str, ScannerSettings] = {}
    for name, s in spec.scanners.items():
        scanners[name] = merged(scanners.get(name), s, "LMS511")
    for name, m in spec.imus.items():
        imus[name] = merged(imus.get(name), m, "BNO055")
    if not scanners:
        raise ScenarioError(f"invalid {source}: rig.scanners: no scanners")
    for name in scanners:
        s = spec.scanners.get(name, ScannerSpec())
        key = f"rig.scanners.{name}.lms511"
        cfg = validate(SimLms511Config, {**lms_base, **s.lms511}, source, key)
        settings[name] = ScannerSettings(cfg=cfg, time_offset_s=s.time_offset_s)
        if s.time_offset_s >= 1.0 / cfg.scan_rate_hz:
            raise ScenarioError(
                f"invalid {source}: rig.scanners.{name}.time_offset_s must be below one scan "
                f"period ({1.0 / cfg.scan_rate_hz:.3f} s)"
            )
    return Rig(scanners=scanners, imus=imus), settings


def _obstructions(specs: list, platform: Platform, start: float, source: str) -> Obstructions:
    moving: list[WalkingPerson | MovingBox] = []
    hidden: list[HiddenLandmark] = []
    for i, o in enumerate(specs):
        if isinstance(o, PersonSpec):
            moving.append(
                WalkingPerson(
                    path_xy_m=np.asarray(o.path_xy_m, dtype=float),
                    floor_z_m=o.floor_z_m,
                    speed_m_s=o.speed_m_s,
                    start_s=start + o.start_s,
                    end_s=math.inf if o.end_s is None else start + o.end_s,
                    name=o.name,
                )
            )
        elif isinstance(o, CraneSpec):
            w = np.asarray(o.waypoints, dtype=float)
            moving.append(
                MovingBox(w[:, 0] + start, w[:, 1:4], tuple(o.size_m), o.wire_top_z_m, o.name)
            )
        else:
            unknown = [n for n in o.primitives if n not in platform.names]
            if unknown:
                raise ScenarioError(
                    f"invalid {source}: obstructions.{i}.primitives: {unknown} not in platform "
                    f"{platform.name!r} (has: {', '.join(platform.names)})"
                )
            hidden.append(HiddenLandmark(tuple(o.primitives), start + o.start_s, start + o.end_s))
    return Obstructions(tuple(moving), tuple(hidden))


def scenario_from_dict(
    data: dict[str, Any],
    source: str = "<scenario>",
    base_dir: Path | None = None,
    defaults: SimConfig | None = None,
) -> Scenario:
    """Validate a scenario given as a dict (as read from TOML). The scenario's ``[lms511]``
    and ``[imu]`` tables override ``defaults`` (e.g. ``LruConfig.sim``; built-in if None)."""
    spec = validate(ScenarioSpec, data, source)
    base_dir = base_dir or CONFIG_DIR / "scenarios"
    if isinstance(spec.platform, dict):
        platform_spec = validate(PlatformSpec, spec.platform, source, "platform")
        platform = platform_from_spec(platform_spec, source)
    else:
        name = spec.platform
        try:
            platform = load_platform(name if Path(name).suffix != ".toml" else base_dir / name)
        except ScenarioError as err:
            raise ScenarioError(f"invalid {source}: platform: {err}") from None
    if any(spec.platform_offset_m):
        platform = platform.shifted(np.asarray(spec.platform_offset_m))
    defaults = defaults or SimConfig()
    lms_base = {**defaults.lms511.model_dump(), **spec.lms511}
    rig, scanners = _rig(spec.rig, lms_base, source)
    imu = validate(SimBno055Config, {**defaults.imu.model_dump(), **spec.imu}, source, "imu")
    lms = validate(SimLms511Config, lms_base, source, "lms511")
    return Scenario(
        name=spec.name or "scenario",
        description=spec.description,
        platform=platform,
        motion=spec.motion,
        rig=rig,
        scanners=scanners,
        imu=imu,
        obstructions=_obstructions(spec.obstructions, platform, spec.start_time_s, source),
        duration_s=spec.duration_s,
        start_time_s=spec.start_time_s,
        sim=defaults.model_copy(update={"lms511": lms, "imu": imu}),
        base_dir=base_dir,
        source_toml=tomli_w.dumps(_jsonable(data)),
    )


def load_scenario(name_or_path: str | Path, defaults: SimConfig | None = None) -> Scenario:
    """A shipped scenario by name (``config/scenarios/NAME.toml``) or a TOML file path;
    its sensor tables override ``defaults`` (built-in if None)."""
    path = resolve(name_or_path, "scenarios", "scenario")
    data = read_toml(path, "scenario")
    data.setdefault("name", path.stem)
    return scenario_from_dict(data, f"scenario file {path}", path.parent, defaults)


def _jsonable(data: Any) -> Any:
    if isinstance(data, dict):
        return {str(k): _jsonable(v) for k, v in data.items() if v is not None}
    if isinstance(data, (list, tuple)):
        return [_jsonable(v) for v in data]
    return data
