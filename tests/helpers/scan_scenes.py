"""A small ray caster for synthetic LMS511 scans with known answers (test and bench helper).

Scenes are in the level frame L: vertical pillars and walls (seen by the horizontal scanner),
horizontal decks and beams along L's y (seen by the vertical scanner), and elliptic
"torsos" for people. Each beam is cast from the body pose at its own time, so motion during
the mirror sweep produces the real skew. Range noise is Gaussian, then quantised.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from lru_core.frames import beam_angles, beam_time_offsets, rpy_to_matrix_batch
from lru_core.types import LaserScan, Mount


@dataclass(frozen=True)
class Pillar:
    """Vertical cylinder at (x, y) with radius r, m."""

    x: float
    y: float
    r: float = 0.18


@dataclass(frozen=True)
class Wall:
    """Vertical plane through the segment (x0, y0)–(x1, y1), m."""

    x0: float
    y0: float
    x1: float
    y1: float


@dataclass(frozen=True)
class EllipticPrism:
    """Vertical elliptic cylinder (a torso): centre, half-axes a (along heading) and b, m."""

    x: float
    y: float
    a: float
    b: float
    heading: float = 0.0


@dataclass(frozen=True)
class Deck:
    """Horizontal plane z = height, bounded in x and y, m."""

    height: float
    x0: float
    x1: float
    y0: float = -50.0
    y1: float = 50.0


@dataclass(frozen=True)
class BeamY:
    """Cylinder along L's y at (x, z), radius r, m."""

    x: float
    z: float
    r: float


@dataclass
class Scene:
    objects: list = field(default_factory=list)


PoseFn = Callable[[NDArray[np.float64]], tuple[NDArray[np.float64], NDArray[np.float64]]]


def static_pose(position=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)) -> PoseFn:
    p = np.asarray(position, dtype=float)
    a = np.asarray(rpy, dtype=float)

    def fn(t):
        n = np.shape(t)[0]
        return np.tile(p, (n, 1)), np.tile(a, (n, 1))

    return fn


def constant_velocity_pose(
    position0=(0.0, 0.0, 0.0), velocity=(0.0, 0.0, 0.0), rpy0=(0.0, 0.0, 0.0), rate=(0, 0, 0)
) -> PoseFn:
    """Pose moving at constant velocity (L) and constant Euler-angle rates from t = 0."""
    p0, v = np.asarray(position0, float), np.asarray(velocity, float)
    a0, w = np.asarray(rpy0, float), np.asarray(rate, float)

    def fn(t):
        t = np.asarray(t, float)[:, None]
        return p0 + v * t, a0 + w * t

    return fn


def _circle_hits(ox, oy, dx, dy, cx, cy, r):
    px, py = ox - cx, oy - cy
    a = dx * dx + dy * dy
    b = 2.0 * (px * dx + py * dy)
    c = px * px + py * py - r * r
    disc = b * b - 4 * a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        t = (-b - np.sqrt(disc)) / (2 * a)
    return np.where((disc >= 0) & (a > 1e-12) & (t > 0), t, np.inf)


def _ray_distances(obj, o, d):
    ox, oy, oz = o[:, 0], o[:, 1], o[:, 2]
    dx, dy, dz = d[:, 0], d[:, 1], d[:, 2]
    if isinstance(obj, Pillar):
        return _circle_hits(ox, oy, dx, dy, obj.x, obj.y, obj.r)
    if isinstance(obj, EllipticPrism):
        c, s = np.cos(obj.heading), np.sin(obj.heading)
        rx = (c * (ox - obj.x) + s * (oy - obj.y)) / obj.a
        ry = (-s * (ox - obj.x) + c * (oy - obj.y)) / obj.b
        rdx = (c * dx + s * dy) / obj.a
        rdy = (-s * dx + c * dy) / obj.b
        return _circle_hits(rx, ry, rdx, rdy, 0.0, 0.0, 1.0)
    if isinstance(obj, BeamY):
        return _circle_hits(ox, oz, dx, dz, obj.x, obj.z, obj.r)
    if isinstance(obj, Wall):
        ex, ey = obj.x1 - obj.x0, obj.y1 - obj.y0
        den = dx * (-ey) + dy * ex
        wx, wy = obj.x0 - ox, obj.y0 - oy
        with np.errstate(invalid="ignore", divide="ignore"):
            t = (wx * (-ey) + wy * ex) / den
            s = (dx * wy - dy * wx) / den
        ok = (np.abs(den) > 1e-12) & (t > 0) & (s >= 0) & (s <= 1)
        return np.where(ok, t, np.inf)
    if isinstance(obj, Deck):
        with np.errstate(invalid="ignore", divide="ignore"):
            t = (obj.height - oz) / dz
            x, y = ox + t * dx, oy + t * dy  # inf · 0 for beams parallel to the deck
        ok = (np.abs(dz) > 1e-12) & (t > 0) & (x >= obj.x0) & (x <= obj.x1)
        ok &= (y >= obj.y0) & (y <= obj.y1)
        return np.where(ok, t, np.inf)
    raise TypeError(obj)


def render_scan(
    scene: Scene,
    mount: Mount,
    pose: PoseFn,
    t0: float = 0.0,
    scanner: str = "horizontal",
    noise_sigma: float = 0.007,
    quantisation: float = 0.001,
    rng: np.random.Generator | None = None,
    mixed_pixel_prob: float = 0.0,
    n_beams: int = 1141,
    start_deg: float = -95.0,
    step_deg: float = 1.0 / 6.0,
    rate_hz: float = 25.0,
    max_range: float = 80.0,
) -> LaserScan:
    """One scan of ``scene`` from a scanner on ``mount``; the body follows ``pose(t)``."""
    rng = rng if rng is not None else np.random.default_rng(0)
    start, step = np.deg2rad(start_deg), np.deg2rad(step_deg)
    ang = beam_angles(start, step, n_beams)
    times = t0 + beam_time_offsets(step, n_beams, rate_hz)
    pos, rpy = pose(times)
    r_lb = rpy_to_matrix_batch(rpy)
    s_dir = np.stack([np.cos(ang), np.sin(ang), np.zeros_like(ang)], axis=1)
    b_dir = s_dir @ mount.rotation.T
    d = np.einsum("nij,nj->ni", r_lb, b_dir)
    o = pos + r_lb @ mount.position
    best = np.full(n_beams, np.inf)
    for obj in scene.objects:
        best = np.minimum(best, _ray_distances(obj, o, d))
    hit = np.isfinite(best) & (best < max_range)
    ranges = np.where(hit, best, 0.0)
    if mixed_pixel_prob > 0:
        jump = np.abs(np.diff(ranges)) > 0.3
        both = hit[:-1] & hit[1:]
        for i in np.flatnonzero(jump & both):
            if rng.random() < mixed_pixel_prob:
                near = i if ranges[i] < ranges[i + 1] else i + 1
                far = i + 1 if near == i else i
                ranges[near] = ranges[near] + rng.uniform(0.2, 0.8) * (ranges[far] - ranges[near])
    if noise_sigma > 0:
        ranges = np.where(hit, ranges + rng.normal(0.0, noise_sigma, n_beams), 0.0)
    if quantisation > 0:
        ranges = np.round(ranges / quantisation) * quantisation
    return LaserScan(
        t=t0,
        scanner=scanner,
        start_angle_rad=float(start),
        step_rad=float(step),
        scan_rate_hz=rate_hz,
        ranges=np.maximum(ranges, 0.0).astype(np.float32),
    )


def pillar_field_scene(wall: bool = True) -> Scene:
    """The bench scene: pillars r = 0.18 m at 8–11 m and a wall behind them."""
    objs: list = [
        Pillar(8.0, -2.5),
        Pillar(9.5, 1.0),
        Pillar(11.0, 3.5),
        Pillar(10.0, -5.5),
    ]
    if wall:
        objs.append(Wall(12.5, -14.0, 12.5, 14.0))
    return Scene(objs)


def walking_person(x: float, y: float, phase: float, heading: float = 0.0) -> list:
    """Two legs (r 0.07 m) a stride apart and a torso (0.22 × 0.13 m)."""
    c, s = np.cos(heading), np.sin(heading)
    stride = 0.25 * np.sin(phase)
    legs = [
        Pillar(x + c * stride - s * 0.1, y + s * stride + c * 0.1, 0.07),
        Pillar(x - c * stride + s * 0.1, y - s * stride - c * 0.1, 0.07),
    ]
    return legs + [EllipticPrism(x, y, 0.13, 0.22, heading)]
