"""Random target platforms and the scenarios around them, for evaluating on a population.

``random_platform(population_seed, index)`` draws one platform; the same pair always gives
the same platform (its generator is seeded with both numbers), and a platform does not depend
on how many others were drawn. About a quarter are wind turbines, the rest jacket-like
structures. :data:`RANGES` states what is varied and over which ranges:

* jacket-like: 3–6 vertical legs of 0.1–1 m radius (each its own) whose centres lie 6.5–20 m
  ahead; sometimes a wall behind the foreground objects (a yawed plane), a row of thin posts
  in front, box corners (yawed boxes standing through the horizontal scan plane); slabs and
  horizontal tubes above and below for the vertical scanner;
* wind turbine: a monopile 4–10 m across whose face is 6.5–12 m ahead, a boat landing in
  front (two vertical tubes with bars, and a rest platform; the face moves back so that
  the landing, too, is 6.5 m or more ahead) and the transition-piece platform above;
* for every platform: the scanners' mounts off nominal (or not), the systematic range-error
  pattern on or off (its seed and scale drawn), and the scanner noise.

:meth:`GeneratedPlatform.scenario` puts a platform in one of :data:`SEAS`;
:meth:`GeneratedPlatform.write` writes the platform and its scenarios as TOML files, so a
failing one reruns with ``lru simulate --scenario FILE``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from ._toml import validate
from .platforms import Platform, PlatformSpec, platform_from_spec

WIND_TURBINE_FRACTION = 0.25
NEAREST_SURFACE_M = 6.5
"""No generated surface is nearer than this, m: the default box's near edge (the LRU's
6.5–20 m working range)."""

RANGES: dict[str, tuple[float, float]] = {
    "legs": (3, 6),
    "leg_radius_m": (0.1, 1.0),
    "leg_x_m": (NEAREST_SURFACE_M, 20.0),
    "leg_y_m": (-9.0, 9.0),
    "post_radius_m": (0.02, 0.05),
    "monopile_diameter_m": (4.0, 10.0),
    "monopile_face_x_m": (NEAREST_SURFACE_M, 12.0),
    "landing_tube_radius_m": (0.1, 0.3),
    "transition_platform_z_m": (5.0, 11.0),
    "mount_offset_m": (-0.05, 0.05),
    "mount_angle_offset_deg": (-1.5, 1.5),
    "systematic_error_scale": (0.4, 1.0),
    "range_noise_m": (0.007, 0.012),
}
"""What the generator varies, over which closed ranges (tests check the draws against it)."""


@dataclass(frozen=True)
class Sea:
    """One sea state the population is evaluated in."""

    name: str
    hs_m: float
    tz_s: float
    gamma: float


SEAS: tuple[Sea, ...] = (
    Sea("Hs 1.5 m / Tz 5.5 s", 1.5, 5.5, 3.3),
    Sea("Hs 2.5 m / Tz 6.5 s", 2.5, 6.5, 2.0),
)


@dataclass(frozen=True)
class GeneratedPlatform:
    """A drawn platform: its primitives (as a platform TOML table), scanner settings and
    the parameters that were drawn (to print when it is the worst)."""

    population_seed: int
    index: int
    kind: str
    """"jacket" or "wind_turbine"."""
    table: dict[str, Any] = field(repr=False)
    """The platform as a ``config/platforms`` TOML table."""
    parameters: dict[str, Any] = field(repr=False)
    """The drawn parameters, JSON/TOML-friendly (rounded for reading)."""
    lms511: dict[str, Any] = field(repr=False)
    """``[lms511]`` overrides: noise and the systematic-error pattern."""
    mounts: dict[str, dict[str, Any]] = field(repr=False)
    """``[rig.scanners.NAME]`` overrides: positions and angles off nominal."""

    @property
    def name(self) -> str:
        return f"population_s{self.population_seed}_i{self.index:03d}"

    def platform(self) -> Platform:
        spec = validate(PlatformSpec, self.table, f"generated platform {self.name}")
        return platform_from_spec(spec, f"generated platform {self.name}")

    def sea_seed(self, sea_index: int) -> int:
        """The wave phases of sea ``sea_index`` for this platform (fixed in the scenario)."""
        return int(np.random.default_rng([self.population_seed, self.index, 1 + sea_index])
                   .integers(0, 2**31 - 1))

    def run_seed(self, sea_index: int) -> int:
        """The simulator seed (sensor noise) of this platform in sea ``sea_index``."""
        return 100_000 * self.population_seed + 10 * self.index + sea_index

    def scenario(
        self, sea_index: int, duration_s: float = 30.0, platform_ref: str | None = None
    ) -> dict[str, Any]:
        """The scenario table (as read from TOML) of this platform in ``SEAS[sea_index]``;
        ``platform_ref`` names a platform file instead of inlining the table."""
        sea = SEAS[sea_index]
        scanners: dict[str, dict[str, Any]] = {
            name: dict(mount) for name, mount in self.mounts.items()
        }
        scanners.setdefault("vertical", {})["time_offset_s"] = 0.012
        return {
            "name": f"{self.name}_sea{sea_index}",
            "description": (
                f"Generated {self.kind.replace('_', ' ')} (population seed "
                f"{self.population_seed}, index {self.index}), JONSWAP {sea.name}"
            ),
            "platform": platform_ref if platform_ref is not None else self.table,
            "duration_s": float(duration_s),
            "motion": {
                "type": "jonswap", "hs_m": sea.hs_m, "tz_s": sea.tz_s, "gamma": sea.gamma,
                "seed": self.sea_seed(sea_index),
            },
            "lms511": dict(self.lms511),
            "rig": {"scanners": scanners},
        }

    def write(self, folder: str | Path, duration_s: float = 30.0) -> list[Path]:
        """Write ``NAME.toml`` (the platform) and ``NAME_seaK.toml`` (one scenario per sea,
        referring to it) into ``folder``; returns the paths, platform first."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        platform_path = folder / f"{self.name}.toml"
        header = (
            f"# Generated by lru_core.sim.population.random_platform({self.population_seed}, "
            f"{self.index}).\n"
        )
        platform_path.write_text(header + tomli_w.dumps(self.table), encoding="utf-8")
        paths = [platform_path]
        for k, sea in enumerate(SEAS):
            path = folder / f"{self.name}_sea{k}.toml"
            rerun = (
                f"# Rerun: lru simulate --scenario {path} --seed {self.run_seed(k)} "
                f"--duration {duration_s:g} --out run.sqlite\n"
            )
            scenario = self.scenario(k, duration_s, platform_ref=platform_path.name)
            path.write_text(header + rerun + tomli_w.dumps(scenario), encoding="utf-8")
            paths.append(path)
        return paths


def random_platform(population_seed: int, index: int) -> GeneratedPlatform:
    """Platform ``index`` of the population with seed ``population_seed`` (reproducible)."""
    if population_seed < 0 or index < 0:
        raise ValueError("population seed and index must be >= 0")
    rng = np.random.default_rng([population_seed, index, 0])
    builder = _Builder(rng)
    if rng.random() < WIND_TURBINE_FRACTION:
        kind = "wind_turbine"
        _wind_turbine(builder)
    else:
        kind = "jacket"
        _jacket(builder)
    lms511, mounts = _sensors(rng, builder.parameters)
    name = f"population_s{population_seed}_i{index:03d}"
    table = {
        "name": name,
        "description": f"Generated {kind.replace('_', ' ')}: " + ", ".join(
            f"{k} {v}" for k, v in builder.parameters.items() if not isinstance(v, list)
        ),
        "primitives": builder.primitives,
    }
    return GeneratedPlatform(
        population_seed=int(population_seed),
        index=int(index),
        kind=kind,
        table=table,
        parameters={"kind": kind, **builder.parameters},
        lms511=lms511,
        mounts=mounts,
    )


def population(population_seed: int, count: int) -> list[GeneratedPlatform]:
    """Platforms 0 … count−1 of a population."""
    return [random_platform(population_seed, i) for i in range(count)]


# --- drawing --------------------------------------------------------------------------------


def _r(x: float, digits: int = 3) -> float:
    return round(float(x), digits)


class _Builder:
    """Collects primitive tables, the drawn parameters, and footprints in the horizontal
    plane (so that standing objects do not overlap)."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.primitives: list[dict[str, Any]] = []
        self.parameters: dict[str, Any] = {}
        self._footprints: list[tuple[float, float, float]] = []

    def uniform(self, key_or_lo: str | float, hi: float | None = None) -> float:
        lo, hi = RANGES[key_or_lo] if isinstance(key_or_lo, str) else (key_or_lo, hi)
        return float(self.rng.uniform(lo, hi))

    def free(self, x: float, y: float, radius: float, gap: float = 0.5) -> bool:
        return all(math.hypot(x - fx, y - fy) > radius + fr + gap
                   for fx, fy, fr in self._footprints)

    def occupy(self, x: float, y: float, radius: float) -> None:
        self._footprints.append((x, y, radius))

    def add(self, name: str, kind: str, center: tuple[float, float, float], **kw: Any) -> None:
        table: dict[str, Any] = {"name": name, "type": kind,
                                 "center_m": [_r(c) for c in center]}
        for key, value in kw.items():
            if isinstance(value, (tuple, list)):
                value = [_r(v) for v in value]
            elif isinstance(value, float):
                value = _r(value)
            table[key] = value
        self.primitives.append(table)

    def height_off_plane(self) -> float:
        """A height above or below the horizontal scanner's band (heave ± ~1.5 m, roll)."""
        return float(self.rng.choice([-1.0, 1.0]) * self.rng.uniform(2.5, 7.0))


def _jacket(b: _Builder) -> None:
    rng = b.rng
    n_legs = int(rng.integers(RANGES["legs"][0], RANGES["legs"][1] + 1))
    radii, xs, ys = [], [], []
    x_lo, x_hi = RANGES["leg_x_m"]
    front = b.uniform(x_lo, 14.0)
    for i in range(n_legs):
        radius = b.uniform("leg_radius_m")
        for _ in range(200):
            x = float(rng.uniform(max(x_lo, front - 0.5), min(x_hi, front + 8.0)))
            y = b.uniform("leg_y_m")
            # The nearest surface stays at NEAREST_SURFACE_M or beyond.
            if x - radius >= x_lo - 1e-9 and b.free(x, y, radius, gap=1.0):
                break
        else:  # pragma: no cover - 200 tries in an 18 m × 8 m area always find room
            raise RuntimeError("no room for a leg")
        b.occupy(x, y, radius)
        b.add(f"leg_{i}", "cylinder", (x, y, -5.0), axis="z", radius_m=radius, length_m=30.0)
        radii.append(_r(radius))
        xs.append(_r(x, 2))
        ys.append(_r(y, 2))
    b.parameters.update(legs=n_legs, leg_radius_m=radii, leg_x_m=xs, leg_y_m=ys)
    nearest = min(x - r for x, r in zip(xs, radii))
    _wall_behind(b, nearest)
    _thin_posts(b, nearest)
    _box_corners(b)
    _slabs_and_tubes(b)


def _wall_behind(b: _Builder, nearest: float) -> None:
    """Half of the jackets get a long wall behind their legs (one surface, many pieces)."""
    wall = b.rng.random() < 0.5
    b.parameters["wall"] = wall
    if wall:
        x_wall = b.uniform(min(nearest + 2.0, 18.0), 20.0)
        yaw = math.radians(b.uniform(-20.0, 20.0))
        width, height = b.uniform(5.0, 14.0), b.uniform(6.0, 10.0)
        b.add("wall", "plane", (x_wall, b.uniform(-4.0, 4.0), b.uniform(-1.0, 1.0)),
              normal=(math.cos(yaw), math.sin(yaw), 0.0), size_m=(width, height),
              reflectivity=b.uniform(0.2, 0.6))
        b.parameters.update(wall_x_m=_r(x_wall, 2), wall_yaw_deg=_r(math.degrees(yaw), 1),
                            wall_width_m=_r(width, 1))


def _thin_posts(b: _Builder, nearest: float) -> None:
    """A row of railing posts in front of the legs, in half of the jackets."""
    rng = b.rng
    posts = int(rng.integers(3, 10)) if rng.random() < 0.5 else 0
    b.parameters["thin_posts"] = posts
    if posts:
        x_post = b.uniform(6.6, max(6.7, nearest - 0.4))
        spacing = b.uniform(1.0, 2.0)
        y0 = b.uniform(-6.0, 6.0 - spacing * (posts - 1)) if spacing * (posts - 1) < 12 else -6.0
        radius = b.uniform("post_radius_m")
        placed = 0
        for k in range(posts):
            y = y0 + k * spacing
            if b.free(x_post, y, radius, gap=0.2):
                b.add(f"post_{k}", "cylinder", (x_post, y, b.uniform(-0.3, 0.3)), axis="z",
                      radius_m=radius, length_m=4.0)
                b.occupy(x_post, y, radius)
                placed += 1
        b.parameters.update(thin_posts=placed, post_x_m=_r(x_post, 2),
                            post_radius_m=_r(radius))


def _box_corners(b: _Builder) -> None:
    """Box corners, which a naive arc detector takes for pillars."""
    rng = b.rng
    corners = int(rng.integers(1, 3)) if rng.random() < 0.5 else 0
    placed = 0
    for k in range(corners):
        size = (b.uniform(0.6, 2.0), b.uniform(0.6, 2.0), b.uniform(6.0, 12.0))
        half = 0.5 * math.hypot(size[0], size[1])
        for _ in range(50):
            x, y = b.uniform(NEAREST_SURFACE_M + half, 18.0), b.uniform(-8.0, 8.0)
            if b.free(x, y, half):
                b.add(f"corner_{k}", "box", (x, y, b.uniform(-1.0, 1.0)), size_m=size,
                      rpy_deg=(0.0, 0.0, b.uniform(20.0, 70.0)))
                b.occupy(x, y, half)
                placed += 1
                break
    b.parameters["box_corners"] = placed


def _slabs_and_tubes(b: _Builder) -> None:
    """What the vertical scanner sees: slabs and horizontal tubes, at least one of them."""
    rng = b.rng
    slabs = int(rng.integers(0, 4))
    tubes = int(rng.integers(0, 4))
    if slabs + tubes == 0:
        slabs = 1
    for k in range(slabs):
        depth, width = b.uniform(0.8, 4.0), b.uniform(4.0, 14.0)
        thickness = b.uniform(0.04, 0.4)
        b.add(f"slab_{k}", "box", (b.uniform(NEAREST_SURFACE_M + depth / 2, 18.0),
                                   b.uniform(-2.0, 2.0),
                                   b.height_off_plane()),
              size_m=(depth, width, thickness), reflectivity=b.uniform(0.2, 0.7))
    for k in range(tubes):
        radius = b.uniform(0.1, 0.5)
        b.add(f"tube_{k}", "cylinder", (b.uniform(7.0, 18.0), b.uniform(-2.0, 2.0),
                                        b.height_off_plane()),
              axis="y", radius_m=radius, length_m=b.uniform(4.0, 14.0))
    b.parameters.update(slabs=slabs, horizontal_tubes=tubes)


def _wind_turbine(b: _Builder) -> None:
    rng = b.rng
    diameter = b.uniform("monopile_diameter_m")
    radius = diameter / 2.0
    face = b.uniform("monopile_face_x_m")
    y_pile = b.uniform(-2.0, 2.0)
    reflectivity = b.uniform(0.3, 0.7)
    # Boat landing: two vertical tubes standing off the face, bars between them, and a rest
    # platform above the waterline.
    standoff = b.uniform(0.6, 1.5)
    width = b.uniform(1.2, 2.6)
    tube_r = b.uniform("landing_tube_radius_m")
    # The nearest surface, the landing, stays at NEAREST_SURFACE_M or beyond, as on the
    # jackets (it came as close as 5 m, inside the default box, which then cut it away).
    face = max(face, NEAREST_SURFACE_M + standoff + tube_r)
    x_pile = face + radius
    b.add("monopile", "cylinder", (x_pile, y_pile, -10.0), axis="z", radius_m=radius,
          length_m=40.0, reflectivity=reflectivity)
    x_tube = face - standoff
    z_tube = b.uniform(-3.0, -1.0)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        b.add(f"landing_tube_{side}", "cylinder", (x_tube, y_pile + sign * width / 2, z_tube),
              axis="z", radius_m=tube_r, length_m=14.0)
    bars = int(rng.integers(2, 5))
    for k in range(bars):
        b.add(f"landing_bar_{k}", "cylinder",
              (x_tube, y_pile, float(np.clip(b.height_off_plane(), -6.0, 4.5))),
              axis="y", radius_m=b.uniform(0.08, 0.16), length_m=width)
    z_rest = b.uniform(2.5, 5.0)
    rest_depth = standoff + 0.6
    b.add("rest_platform", "box", (face - rest_depth / 2 + 0.1, y_pile, z_rest),
          size_m=(rest_depth, width + 0.6, b.uniform(0.05, 0.15)))
    # Transition piece: a short wider cylinder, and its platform overhanging the pile.
    z_tp = b.uniform("transition_platform_z_m")
    overhang = b.uniform(1.0, 3.0)
    b.add("transition_piece", "cylinder", (x_pile, y_pile, z_tp - 2.5), axis="z",
          radius_m=radius + b.uniform(0.05, 0.4), length_m=5.0)
    b.add("tp_platform", "box", (x_pile, y_pile, z_tp),
          size_m=(diameter + 2 * overhang, diameter + 2 * overhang, b.uniform(0.2, 0.6)),
          reflectivity=b.uniform(0.2, 0.6))
    railing = rng.random() < 0.5
    if railing:
        b.add("tp_railing_post", "cylinder", (x_pile - radius - overhang + 0.05, y_pile - 4.0,
                                              z_tp + 0.8),
              axis="z", radius_m=0.03, length_m=1.1,
              repeat={"count": 9, "step_m": [0.0, 1.0, 0.0]})
    b.parameters.update(
        monopile_diameter_m=_r(diameter, 2), monopile_face_x_m=_r(face, 2),
        monopile_y_m=_r(y_pile, 2), landing_standoff_m=_r(standoff, 2),
        landing_width_m=_r(width, 2), landing_tube_radius_m=_r(tube_r),
        landing_bars=bars, rest_platform_z_m=_r(z_rest, 2),
        transition_platform_z_m=_r(z_tp, 2), tp_overhang_m=_r(overhang, 2),
        tp_railing=railing,
    )


def _sensors(
    rng: np.random.Generator, parameters: dict[str, Any]
) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
    """Scanner noise, systematic-error pattern and mounts of one platform's run."""
    noise = float(rng.uniform(*RANGES["range_noise_m"]))
    systematic = rng.random() < 0.5
    lms511: dict[str, Any] = {"range_noise_m": _r(noise, 4)}
    if systematic:
        lms511["systematic_error_scale"] = _r(rng.uniform(*RANGES["systematic_error_scale"]), 2)
        lms511["systematic_seed"] = int(rng.integers(0, 2**31 - 1))
    else:
        lms511["systematic_error_scale"] = 0.0
    mounts: dict[str, dict[str, Any]] = {}
    offsets = rng.random() < 0.5
    if offsets:
        nominal = {"horizontal": (0.0, 0.0, 0.0), "vertical": (90.0, 0.0, 0.0)}
        for name, rpy0 in nominal.items():
            position = rng.uniform(*RANGES["mount_offset_m"], 3)
            angles = np.asarray(rpy0) + rng.uniform(*RANGES["mount_angle_offset_deg"], 3)
            mounts[name] = {"position_m": [_r(v, 4) for v in position],
                            "rpy_deg": [_r(v, 3) for v in angles]}
    parameters.update(
        range_noise_mm=_r(1e3 * noise, 1),
        systematic_error_scale=lms511["systematic_error_scale"],
        mount_offsets=offsets,
    )
    return lms511, mounts
