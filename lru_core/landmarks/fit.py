"""Least-squares refits of landmark inliers, with parameter covariances.

* Lines: total least squares (PCA of the inliers). Parameters ``(α, d)``: unit normal
  ``n = (cos α, sin α)`` and offset ``d = n·q`` for points q on the line.
* Circles: Taubin's algebraic fit (Newton form, Chernov 2010) as the start, then a few
  Gauss–Newton iterations of the geometric distance ``‖q − c‖ − r`` with Huber weights.
  Parameters ``(c_x, c_y, r)``.

Covariances are ``σ² (JᵀWJ)⁻¹`` with σ estimated from the residuals and floored at the sensor
noise (a fit on a handful of points must not look better than the scanner is).
The compiled kernels work on index lists into a shared point array; thin wrappers take
(N, 2) arrays.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .types import CircleFit, LineFit


@numba.njit(cache=True)
def _line_tls(pts, idx, sigma_floor):  # pragma: no cover - compiled
    """TLS line through pts[idx] → (nx, ny, d, var_α, var_d, cov_αd, rms, s_min, s_max)."""
    n = idx.shape[0]
    mx = 0.0
    my = 0.0
    for k in range(n):
        mx += pts[idx[k], 0]
        my += pts[idx[k], 1]
    mx /= n
    my /= n
    sxx = 0.0
    syy = 0.0
    sxy = 0.0
    for k in range(n):
        dx = pts[idx[k], 0] - mx
        dy = pts[idx[k], 1] - my
        sxx += dx * dx
        syy += dy * dy
        sxy += dx * dy
    # Direction = major eigenvector of the scatter; normal ⟂ to it.
    theta = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
    tx = np.cos(theta)
    ty = np.sin(theta)
    nx = -ty
    ny = tx
    d = nx * mx + ny * my
    if d < 0.0:
        nx = -nx
        ny = -ny
        d = -d
    # Keep (t, n) right-handed so that the along-line coordinate has a fixed sense.
    tx = ny
    ty = -nx
    ss = 0.0
    ee = 0.0
    s_min = 1e300
    s_max = -1e300
    for k in range(n):
        px = pts[idx[k], 0]
        py = pts[idx[k], 1]
        e = nx * px + ny * py - d
        ee += e * e
        s = tx * (px - mx) + ty * (py - my)
        ss += s * s
        if s < s_min:
            s_min = s
        if s > s_max:
            s_max = s
    rms = np.sqrt(ee / n)
    sigma2 = ee / max(n - 2, 1)
    if sigma2 < sigma_floor * sigma_floor:
        sigma2 = sigma_floor * sigma_floor
    var_a = sigma2 / max(ss, 1e-12)
    # d = n(α)·c: dd/dα = t'·c with t' = dn/dα.
    lever = -ny * mx + nx * my
    var_d = sigma2 / n + lever * lever * var_a
    cov_ad = lever * var_a
    c_s = tx * mx + ty * my
    return nx, ny, d, var_a, var_d, cov_ad, rms, c_s + s_min, c_s + s_max


@numba.njit(cache=True, inline="always")
def _tls_ee(n, sx, sy, sxx, syy, sxy):  # pragma: no cover - compiled
    """Sum of squared perpendicular residuals of the TLS line through n points with these
    coordinate sums (the scatter's smaller eigenvalue)."""
    if n < 2:
        return 0.0
    a = sxx - sx * sx / n
    c = syy - sy * sy / n
    b = sxy - sx * sy / n
    return max(0.5 * (a + c) - np.sqrt(0.25 * (a - c) ** 2 + b * b), 0.0)


@numba.njit(cache=True)
def _line_and_corner_ee(pts, idx, min_side):  # pragma: no cover - compiled
    """For points pts[idx] in order: the squared-residual sums of one TLS line through all of
    them, and of the best two lines meeting at one split point (each side ≥ ``min_side``
    points; inf if there are too few). How an arc tells itself from a flat face or a corner."""
    n = idx.shape[0]
    csx = np.zeros(n + 1)
    csy = np.zeros(n + 1)
    csxx = np.zeros(n + 1)
    csyy = np.zeros(n + 1)
    csxy = np.zeros(n + 1)
    # Relative to the first point: the sums stay well conditioned far from the origin.
    ox = pts[idx[0], 0]
    oy = pts[idx[0], 1]
    for k in range(n):
        x = pts[idx[k], 0] - ox
        y = pts[idx[k], 1] - oy
        csx[k + 1] = csx[k] + x
        csy[k + 1] = csy[k] + y
        csxx[k + 1] = csxx[k] + x * x
        csyy[k + 1] = csyy[k] + y * y
        csxy[k + 1] = csxy[k] + x * y
    one = _tls_ee(n, csx[n], csy[n], csxx[n], csyy[n], csxy[n])
    two = np.inf
    for k in range(min_side, n - min_side + 1):
        left = _tls_ee(k, csx[k], csy[k], csxx[k], csyy[k], csxy[k])
        right = _tls_ee(
            n - k, csx[n] - csx[k], csy[n] - csy[k], csxx[n] - csxx[k], csyy[n] - csyy[k],
            csxy[n] - csxy[k],
        )
        two = min(two, left + right)
    return one, two


@numba.njit(cache=True)
def _circle_taubin(pts, idx):  # pragma: no cover - compiled
    """Taubin algebraic circle through pts[idx] → (cx, cy, r, ok)."""
    n = idx.shape[0]
    mx = 0.0
    my = 0.0
    for k in range(n):
        mx += pts[idx[k], 0]
        my += pts[idx[k], 1]
    mx /= n
    my /= n
    mxx = myy = mxy = mxz = myz = mzz = 0.0
    for k in range(n):
        xi = pts[idx[k], 0] - mx
        yi = pts[idx[k], 1] - my
        zi = xi * xi + yi * yi
        mxy += xi * yi
        mxx += xi * xi
        myy += yi * yi
        mxz += xi * zi
        myz += yi * zi
        mzz += zi * zi
    mxx /= n
    myy /= n
    mxy /= n
    mxz /= n
    myz /= n
    mzz /= n
    mz = mxx + myy
    cov_xy = mxx * myy - mxy * mxy
    var_z = mzz - mz * mz
    a3 = 4.0 * mz
    a2 = -3.0 * mz * mz - mzz
    a1 = var_z * mz + 4.0 * cov_xy * mz - mxz * mxz - myz * myz
    a0 = mxz * (mxz * myy - myz * mxy) + myz * (myz * mxx - mxz * mxy) - var_z * cov_xy
    a22 = a2 + a2
    a33 = a3 + a3 + a3
    x = 0.0
    y = a0
    for _ in range(99):
        dy = a1 + x * (a22 + a33 * x)
        if dy == 0.0:
            break
        xnew = x - y / dy
        if xnew == x or not np.isfinite(xnew):
            break
        ynew = a0 + xnew * (a1 + xnew * (a2 + xnew * a3))
        if abs(ynew) >= abs(y):
            break
        x = xnew
        y = ynew
    det = x * x - x * mz + cov_xy
    if det == 0.0 or not np.isfinite(det):
        return 0.0, 0.0, 0.0, False
    xc = (mxz * (myy - x) - myz * mxy) / det / 2.0
    yc = (myz * (mxx - x) - mxz * mxy) / det / 2.0
    r = np.sqrt(xc * xc + yc * yc + mz)
    return xc + mx, yc + my, r, np.isfinite(r)


@numba.njit(cache=True)
def _circle_geometric(pts, idx, cx, cy, r, iters, huber_k, sigma_floor):  # pragma: no cover
    """Gauss–Newton on ‖q − c‖ − r with Huber weights → (cx, cy, r, rms, cov (3,3), ok)."""
    n = idx.shape[0]
    cov = np.zeros((3, 3))
    a = np.zeros((3, 3))
    g = np.zeros(3)
    for it in range(iters + 1):
        a[:, :] = 0.0
        g[:] = 0.0
        ee = 0.0
        wsum = 0.0
        for k in range(n):
            dx = pts[idx[k], 0] - cx
            dy = pts[idx[k], 1] - cy
            dist = np.sqrt(dx * dx + dy * dy)
            if dist < 1e-9:
                continue
            e = dist - r
            ae = abs(e)
            w = 1.0 if ae <= huber_k else huber_k / ae
            j0 = -dx / dist
            j1 = -dy / dist
            j2 = -1.0
            a[0, 0] += w * j0 * j0
            a[0, 1] += w * j0 * j1
            a[0, 2] += w * j0 * j2
            a[1, 1] += w * j1 * j1
            a[1, 2] += w * j1 * j2
            a[2, 2] += w * j2 * j2
            g[0] += w * j0 * e
            g[1] += w * j1 * e
            g[2] += w * j2 * e
            ee += w * e * e
            wsum += w
        a[1, 0] = a[0, 1]
        a[2, 0] = a[0, 2]
        a[2, 1] = a[1, 2]
        if it == iters:
            break
        det = np.linalg.det(a)
        if not (abs(det) > 1e-18):
            return cx, cy, r, 0.0, cov, False
        step = np.linalg.solve(a, g)
        cx -= step[0]
        cy -= step[1]
        r -= step[2]
        if abs(step[0]) + abs(step[1]) + abs(step[2]) < 1e-9:
            # One more pass to evaluate the normal matrix at the solution.
            iters = it + 1
    det = np.linalg.det(a)
    if not (abs(det) > 1e-18) or wsum <= 3.0:
        return cx, cy, r, 0.0, cov, False
    rms = np.sqrt(ee / wsum)
    sigma2 = ee / (wsum - 3.0) if wsum > 3.0 else ee
    if sigma2 < sigma_floor * sigma_floor:
        sigma2 = sigma_floor * sigma_floor
    cov = np.linalg.inv(a) * sigma2
    return cx, cy, r, rms, cov, True


@numba.njit(cache=True)
def _circle_fit(pts, idx, iters, huber_k, sigma_floor):  # pragma: no cover - compiled
    cx, cy, r, ok = _circle_taubin(pts, idx)
    if not ok:
        return cx, cy, r, 0.0, np.zeros((3, 3)), False
    return _circle_geometric(pts, idx, cx, cy, r, iters, huber_k, sigma_floor)


class FitError(ValueError):
    """Too few or degenerate points for a fit."""


def _as_points(points: ArrayLike, minimum: int) -> NDArray[np.float64]:
    p = np.ascontiguousarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise FitError(f"points must have shape (N, 2), got {p.shape}")
    if p.shape[0] < minimum:
        raise FitError(f"need at least {minimum} points, got {p.shape[0]}")
    return p


def fit_line(points: ArrayLike, noise_sigma_m: float = 0.0) -> LineFit:
    """Total-least-squares line through (N, 2) points (N ≥ 2)."""
    p = _as_points(points, 2)
    nx, ny, d, var_a, var_d, cov_ad, rms, s0, s1 = _line_tls(
        p, np.arange(p.shape[0]), noise_sigma_m
    )
    n = np.array([nx, ny])
    t = np.array([ny, -nx])
    return LineFit(
        normal=n,
        offset=float(d),
        start=d * n + s0 * t,
        end=d * n + s1 * t,
        covariance=np.array([[var_a, cov_ad], [cov_ad, var_d]]),
        rms=float(rms),
    )


def fit_circle(
    points: ArrayLike,
    noise_sigma_m: float = 0.0,
    huber_k_m: float = 0.02,
    iterations: int = 5,
) -> CircleFit:
    """Taubin start + Gauss–Newton geometric circle fit to (N, 2) points (N ≥ 3)."""
    p = _as_points(points, 3)
    cx, cy, r, rms, cov, ok = _circle_fit(
        p, np.arange(p.shape[0]), iterations, huber_k_m, noise_sigma_m
    )
    if not ok:
        raise FitError("degenerate circle fit (collinear points?)")
    return CircleFit(centre=np.array([cx, cy]), radius=float(r), covariance=cov, rms=float(rms))
