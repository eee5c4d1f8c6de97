"""Levelled 2-D planes of the two scanners and the map from a 2-D fit to the 6-DoF pose.

A point seen by a scanner, ``s = (r cos θ, r sin θ, 0)`` in S, lies at ``p_B = R_BS s + t_BS``
in B and at ``q = p + R_LB p_B`` in L (:mod:`lru_core.frames`). Matching happens in 2-D:

* Horizontal scanner ("xy"): ``u = [R_LB p_B]_xy``. Because a rotation about L's z commutes with
  the projection to x–y, vertical structures (pillars, walls) satisfy
  ``map_xy = p_xy + Rot2(δyaw) u`` exactly, whatever roll, pitch and heave are. A 2-D rigid fit
  ``map ≈ Rot2(φ) u + t`` then measures ``x = t_x, y = t_y, yaw = yaw_est + φ``.
* Vertical scanner ("xz"): ``w = [R_LB p_B]_(x, z)``. Structures running along L's y (deck
  edges, beams, decks) project exactly. A fit ``map ≈ Rot2(φ) w + t`` in (x, z) measures
  ``x = t_x, z = t_z, pitch = pitch_est − φ``: a pitch error δ is ``Ry(δ)`` on the left, which
  acts on (x, z) as ``Rot2(−δ)``. (The pitch row assumes the heading change since the
  reference is small; the exact axis is ``Rz(yaw)·e_y``.)
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .frames import rpy_to_matrix
from .types import Mount, PoseAxis

Projection = Literal["xy", "xz"]
"""Which levelled plane a scanner's points are projected to."""

PLANE_AXES: dict[str, tuple[int, int]] = {"xy": (0, 1), "xz": (0, 2)}
"""Indices into (x, y, z) of a plane's first and second axis."""


class ProjectionError(ValueError):
    """A mount or setting does not give a usable scan plane."""


def projection_for_mount(mount: Mount, override: str = "auto") -> Projection:
    """The plane for a scanner: the scan-plane normal (S's z in B) closest to B's z → "xy",
    closest to B's y → "xz"; ``override`` "xy"/"xz" wins."""
    if override in ("xy", "xz"):
        return override  # type: ignore[return-value]
    if override != "auto":
        raise ProjectionError(f"projection must be 'auto', 'xy' or 'xz', got {override!r}")
    normal = np.abs(mount.rotation[:, 2])
    if normal[2] >= normal[1] and normal[2] >= normal[0]:
        return "xy"
    if normal[1] >= normal[0]:
        return "xz"
    raise ProjectionError(
        "scan plane normal is closest to B's x axis: neither a horizontal nor a vertical "
        "scanner; set the projection explicitly"
    )


def rot2(angle: float) -> NDArray[np.float64]:
    """2-D rotation matrix by ``angle`` rad."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def level_points(
    points_body: ArrayLike, rpy: ArrayLike, projection: Projection
) -> NDArray[np.float64]:
    """(N, 3) points in B → (N, 2) levelled plane coordinates ``[R_LB p_B]`` (m)."""
    a, b = PLANE_AXES[projection]
    levelled = np.asarray(points_body, dtype=float) @ rpy_to_matrix(*np.asarray(rpy)).T
    return levelled[:, [a, b]]


def plane_angle_axis(projection: Projection) -> tuple[PoseAxis, float]:
    """The pose angle a 2-D rotation φ measures, and its sign: yaw = yaw_est + φ ("xy"),
    pitch = pitch_est − φ ("xz")."""
    return (PoseAxis.YAW, 1.0) if projection == "xy" else (PoseAxis.PITCH, -1.0)


def plane_pose_axes(projection: Projection) -> tuple[int, int, int]:
    """The three pose axes (of x, y, z, roll, pitch, yaw) a fit in the plane measures."""
    a, b = PLANE_AXES[projection]
    return a, b, int(plane_angle_axis(projection)[0])


def plane_to_pose(
    projection: Projection,
    translation: ArrayLike,
    angle: float,
    rpy_est: ArrayLike,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Map a 2-D fit ``(t, φ)`` to pose values.

    Returns ``(z, H, A)``: ``z`` (3,) measured (first axis, second axis, angle) in m / rad,
    ``H`` (3, 6) selecting them from the pose, and ``A`` (3, 3) the Jacobian of ``z`` with
    respect to ``(t_a, t_b, φ)`` (so a fit covariance ``C`` becomes ``A C Aᵀ``).
    """
    a, b = PLANE_AXES[projection]
    angle_axis, sign = plane_angle_axis(projection)
    t = np.asarray(translation, dtype=float)
    z = np.array([t[0], t[1], float(np.asarray(rpy_est)[angle_axis - 3]) + sign * angle])
    h = np.zeros((3, 6))
    h[0, a] = 1.0
    h[1, b] = 1.0
    h[2, int(angle_axis)] = 1.0
    return z, h, np.diag([1.0, 1.0, sign])


def plane_position(position: ArrayLike, projection: Projection) -> NDArray[np.float64]:
    """The (2,) plane components of a 3-D position in L."""
    a, b = PLANE_AXES[projection]
    p = np.asarray(position, dtype=float)
    return np.array([p[a], p[b]])


def scanner_origin_in_plane(
    mount: Mount, rpy: ArrayLike, projection: Projection
) -> NDArray[np.float64]:
    """Where the scanner sits in the levelled plane, relative to B's origin (m)."""
    return level_points(mount.position[None, :], rpy, projection)[0]
