"""Stage 4: 2-D rigid registration ``target ≈ Rot2(φ) · source + t`` (thesis 4.4.1).

Three residuals, one result type:

* :func:`align` with ``point_to_point`` — the thesis's ICP: KD-tree nearest neighbours and
  the weighted SVD rigid fit of eq. 4.12–4.16 (with the ``det(VUᵀ)`` reflection fix),
  stopped by table 4.1 (maxIter, minIter, ε on the mean squared distance) or a tiny update.
* :func:`align` with ``point_to_line`` — Gauss–Newton on the distance along the target's
  local normals (estimated by PCA of its neighbours).
* :func:`align_to_landmarks` — the default: Gauss–Newton on the distances of the current
  inliers to their associated map landmarks (circle ``|‖q − c‖ − r|``, line ``n·q − d``),
  with robust weights. Its covariance also counts a per-landmark range bias (σ
  ``landmark_bias_sigma_m``: the LMS511's systematic error is ±25–35 mm and nearly constant
  over one landmark's beams), so it stays honest. Each point only sees its own landmark,
  so a hidden landmark removes its points and shifts nothing (the centroid problem of
  section 4.4.1).

The covariance is ``σ² (JᵀWJ)⁻¹`` with σ from the weighted residuals (floored at
``noise_floor_m``), plus the landmark-bias term for the landmark fit; ``information`` is its
inverse on the constrained directions. For ICP against points, J uses the target's
normals so that sliding along a wall shows up as the null direction it really is. A
direction the scene does not constrain keeps the seed and shows a near-zero eigenvalue in
``information``: nothing is invented for it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from .config.icp import IcpConfig
from .landmarks.geometry import (
    CX, CY, KIND_ARC, NX, NY, OFFSET, RADIUS, ROW_SIZE, S_MAX, S_MIN, TX, TY,
)
from .landmarks.geometry import KIND_LINE as KIND_LINE  # noqa: F401 - older importers (backend)

_LOSS = {"none": 0, "huber": 1, "cauchy": 2}


@dataclass(frozen=True)
class IcpResult:
    """A 2-D rigid transform mapping source points onto the target / map."""

    angle: float
    """φ, rad (counter-clockwise)."""
    translation: NDArray[np.float64]
    """(2,) t, m."""
    rmse: float
    """RMS of the (unweighted) residuals of the inliers at the solution, m."""
    n_inliers: int
    """Points with a correspondence within ``max_correspondence_m`` and non-zero weight."""
    iterations: int
    """Iterations run."""
    converged: bool
    """True if a stopping criterion other than the iteration limit was met."""
    covariance: NDArray[np.float64]
    """(3, 3) covariance of (t_a, t_b, φ), m² / rad²; huge where unconstrained."""
    information: NDArray[np.float64]
    """(3, 3) inverse covariance ``JᵀWJ / σ²`` (exact zeros along unconstrained directions)."""
    landmarks_used: int = 0
    """Distinct landmarks with at least one inlier (landmark matching only)."""
    landmark_residuals: NDArray[np.float64] | None = None
    """(K,) mean signed residual of each landmark's points at the solution, m (nan if it had
    none; landmark matching only). A landmark whose mean stays off is not where the map says."""
    bias_covariance: NDArray[np.float64] | None = None
    """(3, 3) the part of ``covariance`` due to errors shared by each landmark's points (the
    range biases and, where given, the map landmarks' own uncertainty; landmark matching
    only): an error that repeats from scan to scan while the scene holds still."""

    @property
    def rotation(self) -> NDArray[np.float64]:
        """(2, 2) rotation matrix."""
        c, s = np.cos(self.angle), np.sin(self.angle)
        return np.array([[c, -s], [s, c]])

    @property
    def transform(self) -> NDArray[np.float64]:
        """(3, 3) homogeneous transform."""
        out = np.eye(3)
        out[:2, :2] = self.rotation
        out[:2, 2] = self.translation
        return out


class IcpError(ValueError):
    """Bad input to the registration (shapes, too few points)."""


def _parse_init(init) -> tuple[NDArray[np.float64], float]:
    if init is None:
        return np.zeros(2), 0.0
    a, b = init
    a_arr = np.asarray(a, dtype=float)
    if a_arr.shape == (2, 2):
        return np.asarray(b, dtype=float).reshape(2), float(np.arctan2(a_arr[1, 0], a_arr[0, 0]))
    return a_arr.reshape(2), float(b)


def rigid_fit_svd(
    source: NDArray[np.float64], target: NDArray[np.float64], weights: NDArray[np.float64] | None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Weighted least-squares rotation R and translation t with ``R p + t ≈ q``
    (eq. 4.12–4.16, Sorkine-Hornung & Rabinovich)."""
    w = np.ones(source.shape[0]) if weights is None else weights
    ws = w.sum()
    p_bar = w @ source / ws
    q_bar = w @ target / ws
    x = source - p_bar
    y = target - q_bar
    s = (x * w[:, None]).T @ y
    u, _, vt = np.linalg.svd(s)
    v = vt.T
    d = np.diag([1.0, np.sign(np.linalg.det(v @ u.T)) or 1.0])
    r = v @ d @ u.T
    return r, q_bar - r @ p_bar


def _robust_weights(e: NDArray[np.float64], cfg: IcpConfig) -> NDArray[np.float64]:
    a = np.abs(e)
    if cfg.robust_loss == "huber":
        w = np.minimum(1.0, cfg.robust_scale_m / np.maximum(a, 1e-12))
    elif cfg.robust_loss == "cauchy":
        w = 1.0 / (1.0 + (a / cfg.robust_scale_m) ** 2)
    else:
        w = np.ones_like(a)
    return np.where(a <= cfg.max_correspondence_m, w, 0.0)


def estimate_normals(points: NDArray[np.float64], k: int = 5, tree=None) -> NDArray[np.float64]:
    """(M, 2) unit normals from PCA of each point's k nearest neighbours."""
    pts = np.asarray(points, dtype=float)
    k = int(min(k, pts.shape[0]))
    tree = cKDTree(pts) if tree is None else tree
    _, nb = tree.query(pts, k=k)
    nb = nb.reshape(pts.shape[0], k)
    q = pts[nb] - pts[nb].mean(axis=1, keepdims=True)
    sxx = np.einsum("ij,ij->i", q[:, :, 0], q[:, :, 0])
    syy = np.einsum("ij,ij->i", q[:, :, 1], q[:, :, 1])
    sxy = np.einsum("ij,ij->i", q[:, :, 0], q[:, :, 1])
    theta = 0.5 * np.arctan2(2 * sxy, sxx - syy)
    return np.stack([-np.sin(theta), np.cos(theta)], axis=1)


def _pinv_step(a: NDArray[np.float64], g: NDArray[np.float64], scale: float) -> NDArray[np.float64]:
    """−A⁺g in coordinates where φ is scaled to metres, dropping null directions."""
    s = np.array([1.0, 1.0, 1.0 / scale])
    a_s = a * s[:, None] * s[None, :]
    lam, vec = np.linalg.eigh(a_s)
    keep = lam > 1e-9 * max(lam[-1], 1e-300)
    step_s = -(vec[:, keep] @ ((vec[:, keep].T @ (g * s)) / lam[keep]))
    return step_s * s


@numba.njit(cache=True)
def _cov_info(a, ee, wsum, floor, scale):  # pragma: no cover - compiled
    """σ² from weighted residuals (floored), information A/σ² and its (pseudo-)inverse."""
    sigma2 = ee / max(wsum - 3.0, 1.0)
    if sigma2 < floor * floor:
        sigma2 = floor * floor
    info = a / sigma2
    sv = np.array([1.0, 1.0, 1.0 / scale])
    lam, vec = np.linalg.eigh(info * np.outer(sv, sv))
    tiny = max(lam[2], 1e-300) * 1e-15 + 1e-300
    cov = np.zeros((3, 3))
    for p in range(3):
        lp = max(lam[p], tiny)
        for i in range(3):
            for j in range(3):
                cov[i, j] += vec[i, p] * vec[j, p] / lp
    return cov * np.outer(sv, sv), info


@numba.njit(cache=True)
def sym_eig3(m):  # pragma: no cover - compiled
    """Eigen-decomposition of a symmetric 3×3 matrix (ascending eigenvalues)."""
    return np.linalg.eigh(m)


def _finish(a, ee, wsum, cfg: IcpConfig) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    return _cov_info(
        np.ascontiguousarray(a, dtype=np.float64), float(ee), float(wsum), cfg.noise_floor_m,
        cfg.observability_length_m,
    )


def align(
    source: ArrayLike,
    target: ArrayLike,
    init=None,
    cfg: IcpConfig | None = None,
    method: str | None = None,
    target_normals: NDArray[np.float64] | None = None,
    target_tree: cKDTree | None = None,
) -> IcpResult:
    """ICP of ``source`` (N, 2) onto ``target`` (M, 2).

    ``init`` is ``(t, φ)`` or ``(R, t)`` (the filter's prediction); ``method`` overrides
    ``cfg.point_method`` ("point_to_point" or "point_to_line").
    """
    cfg = cfg if cfg is not None else IcpConfig()
    src = np.asarray(source, dtype=float)
    tgt = np.asarray(target, dtype=float)
    if src.ndim != 2 or src.shape[1] != 2 or tgt.ndim != 2 or tgt.shape[1] != 2:
        raise IcpError(f"source and target must be (N, 2); got {src.shape} and {tgt.shape}")
    if src.shape[0] < 3 or tgt.shape[0] < 3:
        raise IcpError("ICP needs at least 3 source and 3 target points")
    method = method or cfg.point_method
    tree = cKDTree(tgt) if target_tree is None else target_tree
    normals = (
        estimate_normals(tgt, tree=tree) if target_normals is None else np.asarray(target_normals)
    )
    t, phi = _parse_init(init)
    rot = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
    min_step_rad = np.deg2rad(cfg.min_update_deg)
    converged = False
    it = 0
    for it in range(1, cfg.max_iterations + 1):
        moved = src @ rot.T + t
        dist, nn = tree.query(moved, distance_upper_bound=cfg.max_correspondence_m)
        valid = np.isfinite(dist)
        if np.count_nonzero(valid) < 3:
            break
        mse = float(np.mean(dist[valid] ** 2))
        if it > cfg.min_iterations and mse < cfg.mse_tolerance_m2:
            converged = True
            it -= 1
            break
        mv, q, nv = moved[valid], tgt[nn[valid]], normals[nn[valid]]
        d_rot, d_t, d_phi = _icp_step(method, mv, q, nv, dist[valid], cfg)
        rot = d_rot @ rot
        t = d_rot @ t + d_t
        if (
            it >= cfg.min_iterations
            and np.hypot(*d_t) < cfg.min_update_m
            and abs(d_phi) < min_step_rad
        ):
            converged = True
            break
    phi = float(np.arctan2(rot[1, 0], rot[0, 0]))
    # Covariance from the point-to-line Jacobian at the solution.
    moved = src @ rot.T + t
    dist, nn = tree.query(moved, distance_upper_bound=cfg.max_correspondence_m)
    valid = np.isfinite(dist)
    mv, q, nv = moved[valid], tgt[nn[valid]], normals[nn[valid]]
    e, w, jac = _point_to_line(mv, q, nv, cfg)
    a = (jac * w[:, None]).T @ jac
    cov, info = _finish(a, float(np.sum(w * e * e)), float(np.sum(w)), cfg)
    return IcpResult(
        angle=phi,
        translation=t,
        rmse=float(np.sqrt(np.mean(dist[valid] ** 2))) if np.any(valid) else float("nan"),
        n_inliers=int(np.count_nonzero(w > 0)),
        iterations=it,
        converged=converged,
        covariance=cov,
        information=info,
    )


def _point_to_line(mv, q, nv, cfg: IcpConfig):
    """Residuals along the target normals ``nv`` of moved points ``mv`` from their matches
    ``q``, their robust weights, and the Jacobian rows of (t, φ) → (e, w, J)."""
    e = np.einsum("ij,ij->i", mv - q, nv)
    w = _robust_weights(e, cfg)
    jac = np.column_stack([nv, nv[:, 1] * mv[:, 0] - nv[:, 0] * mv[:, 1]])
    return e, w, jac


def _icp_step(method: str, mv, q, nv, dist, cfg: IcpConfig):
    """One ICP update of the moved points ``mv`` toward their matches ``q`` (distance
    ``dist``, target normals ``nv``) → (ΔR (2, 2), Δt (2,), Δφ)."""
    if method == "point_to_point":
        w = _robust_weights(dist, cfg)
        d_rot, d_t = rigid_fit_svd(mv, q, w)
        return d_rot, d_t, float(np.arctan2(d_rot[1, 0], d_rot[0, 0]))
    if method == "point_to_line":
        e, w, jac = _point_to_line(mv, q, nv, cfg)
        a = (jac * w[:, None]).T @ jac
        g = (jac * w[:, None]).T @ e
        step = _pinv_step(a, g, cfg.observability_length_m)
        d_phi = float(step[2])
        c, s = np.cos(d_phi), np.sin(d_phi)
        return np.array([[c, -s], [s, c]]), step[:2], d_phi
    raise IcpError(f"unknown ICP method {method!r}")


@numba.njit(cache=True, inline="always")
def _landmark_residual(qx, qy, kind, g, extent_margin):  # pragma: no cover - compiled
    """Signed distance of the point q from landmark row ``g`` and its gradient in q →
    (ok, ∂e/∂q_a, ∂e/∂q_b, e); not ok at an arc's centre or beyond a line's known extent."""
    if kind == KIND_ARC:
        dx = qx - g[CX]
        dy = qy - g[CY]
        dist = np.sqrt(dx * dx + dy * dy)
        if dist < 1e-9:
            return False, 0.0, 0.0, 0.0
        return True, dx / dist, dy / dist, dist - g[RADIUS]
    along = g[TX] * qx + g[TY] * qy
    # Beyond the segment's known extent the wall may end or bend: not matched.
    if along < g[S_MIN] - extent_margin or along > g[S_MAX] + extent_margin:
        return False, 0.0, 0.0, 0.0
    return True, g[NX], g[NY], g[NX] * qx + g[NY] * qy - g[OFFSET]


@numba.njit(cache=True)
def _landmark_gn(pts, lm_index, kinds, geom, tx, ty, phi, max_iter, loss, k, max_corr,
                 extent_margin, scale, min_dt, min_dphi, floor, bias, bias_correlation,
                 free_offset, shape_cov, bias_slope):  # pragma: no cover
    """Gauss–Newton of point-to-landmark residuals with robust weights. The covariance adds,
    per landmark, a range bias of σ = ``bias`` shared by its points (along each point's beam):
    a 200-point wall is then not reported as 14× better than a single point's σ/√n.
    The biases of two landmarks are correlated by ``exp(−d / bias_correlation)``, d their
    distance in (range, ``scale`` × bearing) as the scanner sees them: the systematic error
    is smooth in range and beam angle, so legs at one range share most of theirs and it does
    not average out over them (0 = independent landmarks). ``shape_cov`` (K, 3) is each map
    landmark's own uncertainty, independent between landmarks: an arc's radius variance
    ``[σ_r², 0, 0]`` (a radius off by δr moves every residual on it by −δr), a line's
    ``[σ_α², σ_d², σ_αd]`` (off by (δα, δd) it moves the residual at s = t·q along it by
    −(s·δα + δd), as dn/dα = −t for t = (n_b, −n_a)).
    Lines flagged in ``free_offset`` (K,) get an unknown offset of their own (eliminated from
    the normal equations): they constrain the rotation by their direction, not the
    translation by their position.

    One long kernel on purpose: the iteration and its per-point accumulation are the
    matcher's hot loop, and a split into compiled calls per point would cost more than the
    fit itself."""
    n = pts.shape[0]
    nk = geom.shape[0]
    a = np.zeros((3, 3))
    g = np.zeros(3)
    sja = np.zeros((nk, 3))
    sjr = np.zeros((nk, 3))
    sjs = np.zeros((nk, 3))
    sjf = np.zeros((nk, 3))
    sff = np.zeros(nk)
    sfe = np.zeros(nk)
    a_red = np.zeros((3, 3))
    g_red = np.zeros(3)
    hit = np.zeros(nk, dtype=np.bool_)
    se = np.zeros(nk)
    sw = np.zeros(nk)
    s_range = np.zeros(nk)
    s_cos = np.zeros(nk)
    s_sin = np.zeros(nk)
    ssa = np.zeros((nk, 3))
    ss = np.zeros(nk)
    ext = np.zeros((nk, 6))  # per line: s, range and bearing, each (min, max)
    converged = False
    it = 0
    ee = 0.0
    e2 = 0.0
    wsum = 0.0
    n_in = 0
    sig2 = floor * floor
    b2 = bias * bias
    for it in range(max_iter + 1):
        # The pass whose sums the covariance is made of (the loop breaks after it).
        final = converged or it == max_iter
        slope_sums = bias_slope and final
        c = np.cos(phi)
        s = np.sin(phi)
        a[:, :] = 0.0
        g[:] = 0.0
        sja[:, :] = 0.0
        sjr[:, :] = 0.0
        sjs[:, :] = 0.0
        sjf[:, :] = 0.0
        sff[:] = 0.0
        sfe[:] = 0.0
        hit[:] = False
        se[:] = 0.0
        sw[:] = 0.0
        s_range[:] = 0.0
        s_cos[:] = 0.0
        s_sin[:] = 0.0
        if slope_sums:
            ssa[:, :] = 0.0
            ss[:] = 0.0
            for m in range(nk):
                ext[m, 0] = ext[m, 2] = ext[m, 4] = np.inf
                ext[m, 1] = ext[m, 3] = ext[m, 5] = -np.inf
        ee = 0.0
        e2 = 0.0
        wsum = 0.0
        n_in = 0
        for i in range(n):
            ux = pts[i, 0]
            uy = pts[i, 1]
            rx = c * ux - s * uy
            ry = s * ux + c * uy
            qx = rx + tx
            qy = ry + ty
            m = lm_index[i]
            ok, gx, gy, e = _landmark_residual(qx, qy, kinds[m], geom[m], extent_margin)
            if not ok:
                continue
            ae = abs(e)
            if ae > max_corr:
                continue
            if loss == 1:
                w = 1.0 if ae <= k else k / ae
            elif loss == 2:
                w = 1.0 / (1.0 + (ae / k) ** 2)
            else:
                w = 1.0
            j2 = gy * rx - gx * ry
            j = (gx, gy, j2)
            rr = np.sqrt(rx * rx + ry * ry)
            av = (gx * rx + gy * ry) / rr if rr > 0.0 else 0.0  # residual per metre of range bias
            if free_offset[m]:
                # Its own offset absorbs a range bias along the normal too.
                av = 0.0
                for p in range(3):
                    sjf[m, p] += w * j[p]
                sff[m] += w
                sfe[m] += w * e
            along = geom[m, TX] * qx + geom[m, TY] * qy if kinds[m] != KIND_ARC else 0.0
            for p in range(3):
                g[p] += w * j[p] * e
                sja[m, p] += w * j[p] * av
                sjr[m, p] += w * j[p]
                if kinds[m] != KIND_ARC:
                    sjs[m, p] += w * j[p] * along
                    if slope_sums:
                        ssa[m, p] += w * j[p] * av * along
                for q in range(p, 3):
                    a[p, q] += w * j[p] * j[q]
            if slope_sums and kinds[m] != KIND_ARC and rr > 0.0:
                ss[m] += w * along
                bearing = np.arctan2(ry, rx)
                ext[m, 0] = min(ext[m, 0], along)
                ext[m, 1] = max(ext[m, 1], along)
                ext[m, 2] = min(ext[m, 2], rr)
                ext[m, 3] = max(ext[m, 3], rr)
                ext[m, 4] = min(ext[m, 4], bearing)
                ext[m, 5] = max(ext[m, 5], bearing)
            ee += w * e * e
            e2 += e * e
            wsum += w
            n_in += 1
            hit[m] = True
            se[m] += w * e
            sw[m] += w
            if rr > 0.0:
                s_range[m] += w * rr
                s_cos[m] += w * rx / rr
                s_sin[m] += w * ry / rr
        a[1, 0] = a[0, 1]
        a[2, 0] = a[0, 2]
        a[2, 1] = a[1, 2]
        a_red[:, :] = a
        g_red[:] = g
        for m in range(nk):
            if sff[m] > 0.0:
                for p in range(3):
                    g_red[p] -= sjf[m, p] * sfe[m] / sff[m]
                    for q in range(3):
                        a_red[p, q] -= sjf[m, p] * sjf[m, q] / sff[m]
        if final:
            break
        # Solve in coordinates where φ is in metres; drop null directions.
        sv = np.array([1.0, 1.0, 1.0 / scale])
        a_s = a_red * np.outer(sv, sv)
        lam, vec = np.linalg.eigh(a_s)
        lmax = max(lam[2], 1e-300)
        step = np.zeros(3)
        gs = g_red * sv
        for p in range(3):
            if lam[p] > 1e-9 * lmax:
                coef = 0.0
                for q in range(3):
                    coef += vec[q, p] * gs[q]
                coef /= lam[p]
                for q in range(3):
                    step[q] -= coef * vec[q, p]
        step *= sv
        tx += step[0]
        ty += step[1]
        phi += step[2]
        if np.sqrt(step[0] ** 2 + step[1] ** 2) < min_dt and abs(step[2]) < min_dphi:
            converged = True
    if wsum > 3.0:
        sig2 = max(floor * floor, ee / (wsum - 3.0))
    sb = np.zeros((3, 3))
    for m in range(nk):
        for p in range(3):
            for q in range(3):
                sb[p, q] += sja[m, p] * sja[m, q]
    if bias_correlation > 0.0:
        # Σ_kl C_kl s_k s_lᵀ: the pairs' share (the diagonal C_kk = 1 is above).
        for m in range(nk):
            if sw[m] <= 0.0:
                continue
            for o in range(m + 1, nk):
                if sw[o] <= 0.0:
                    continue
                dr = s_range[m] / sw[m] - s_range[o] / sw[o]
                dth = np.arctan2(s_sin[m] * s_cos[o] - s_cos[m] * s_sin[o],
                                 s_cos[m] * s_cos[o] + s_sin[m] * s_sin[o])
                corr = np.exp(-np.sqrt(dr * dr + (scale * dth) ** 2) / bias_correlation)
                for p in range(3):
                    for q in range(3):
                        sb[p, q] += corr * (sja[m, p] * sja[o, q] + sja[o, p] * sja[m, q])
        # Within a line the bias varies too, smoothly: its slope along the line turns the
        # line (a 9.5 m wall seen in three pieces at 14.5 m turned 0.1–0.15°, far beyond
        # the fit's yaw σ). The LS slope of a bias with that exponential correlation over
        # an extent D (range, scale × bearing) has variance b²/ℓ² · f(D/ℓ), f(a) ≈
        # 2.4 / (a (1 + a²/10)) (2.4/a short, 24/a³ long; exact to ~50 % between); per
        # metre along the line that is times (D / L)², L the line's length.
        for m in range(nk):
            if not bias_slope or kinds[m] == KIND_ARC or free_offset[m] or sw[m] <= 0.0:
                continue
            length = ext[m, 1] - ext[m, 0]
            if length <= 0.0:
                continue
            d = np.sqrt((ext[m, 3] - ext[m, 2]) ** 2 + (scale * (ext[m, 5] - ext[m, 4])) ** 2)
            a_ = d / bias_correlation
            var_slope = 2.4 * d / (bias_correlation * length * length * (1.0 + a_ * a_ / 10.0))
            sbar = ss[m] / sw[m]
            for p in range(3):
                sp = ssa[m, p] - sbar * sja[m, p]
                for q in range(3):
                    sb[p, q] += var_slope * sp * (ssa[m, q] - sbar * sja[m, q])
    sb *= b2
    # Each map landmark's own error, independent between landmarks.
    for m in range(nk):
        va, vd, cad = shape_cov[m, 0], shape_cov[m, 1], shape_cov[m, 2]
        for p in range(3):
            for q in range(3):
                if kinds[m] == KIND_ARC:
                    sb[p, q] += va * sjr[m, p] * sjr[m, q]
                else:
                    sb[p, q] += (va * sjs[m, p] * sjs[m, q] + vd * sjr[m, p] * sjr[m, q]
                                 + cad * (sjs[m, p] * sjr[m, q] + sjr[m, p] * sjs[m, q]))
    cov, info, cov_bias = _sandwich(a_red, sb, sig2, scale)
    mean_res = np.full(nk, np.nan)
    for m in range(nk):
        if sw[m] > 0.0 and not free_offset[m]:
            mean_res[m] = se[m] / sw[m]
    return tx, ty, phi, cov, info, cov_bias, e2, n_in, it, converged, int(hit.sum()), mean_res


@numba.njit(cache=True)
def _sandwich(a, sb, sig2, scale):  # pragma: no cover - compiled
    """Covariance of a robust LS estimate with white noise σ² and errors shared by each
    landmark's points, whose summed outer products are ``sb`` (3, 3):
    ``A⁺ (σ² A + sb) A⁺`` (computed where φ is in metres), its inverse on the constrained
    subspace (exact zeros along unconstrained directions), and the shared part
    ``A⁺ sb A⁺`` alone."""
    sv = np.array([1.0, 1.0, 1.0 / scale])
    sc = np.outer(sv, sv)
    a_s = a * sc
    lam, vec = np.linalg.eigh(a_s)
    lmax = max(lam[2], 1e-300)
    keep = lam > 1e-9 * lmax
    ap = np.zeros((3, 3))
    for p in range(3):
        if keep[p]:
            ap += np.outer(vec[:, p], vec[:, p]) / lam[p]
    c_bias = ap @ (sb * sc) @ ap
    c_s = sig2 * ap + c_bias
    nkeep = int(keep.sum())
    vk = np.zeros((3, nkeep))
    col = 0
    for p in range(3):
        if keep[p]:
            vk[:, col] = vec[:, p]
            col += 1
    info_s = np.zeros((3, 3))
    if nkeep > 0:
        info_s = vk @ np.linalg.inv(vk.T @ c_s @ vk) @ vk.T
    huge = 1.0 / (lmax * 1e-15 + 1e-300)
    for p in range(3):
        if not keep[p]:
            c_s += np.outer(vec[:, p], vec[:, p]) * huge * sig2
    return c_s * sc, info_s / sc, c_bias * sc


def align_to_landmarks(
    points: ArrayLike,
    landmark_index: ArrayLike,
    kinds: ArrayLike,
    geometry: ArrayLike,
    init=None,
    cfg: IcpConfig | None = None,
    extent_margin_m: float = 0.5,
    free_offset: ArrayLike | None = None,
    shape_covariance: ArrayLike | None = None,
    bias_slope: bool = False,
) -> IcpResult:
    """Fit ``points`` (N, 2) to their landmarks: point i belongs to landmark
    ``landmark_index[i]``, whose kind (``KIND_ARC``/``KIND_LINE``) and geometry row are
    ``kinds[m]`` and ``geometry[m]`` (K, 7) in the target frame (m). Lines flagged in
    ``free_offset`` (K,) bool count by their direction only (their offset is a free
    parameter; their ``landmark_residuals`` are nan). ``shape_covariance`` (K, 3) is each
    map landmark's own uncertainty (:meth:`lru_core.association.LandmarkMap.shape_covariances`;
    None: exact), which adds to the fit's covariance. With ``bias_slope`` the covariance also
    counts the slope of each line's range bias along it (``icp.line_bias_slope``)."""
    cfg = cfg if cfg is not None else IcpConfig()
    pts = np.ascontiguousarray(points, dtype=np.float64)
    idx = np.ascontiguousarray(landmark_index, dtype=np.int64)
    kd = np.ascontiguousarray(kinds, dtype=np.int64)
    geom = np.ascontiguousarray(geometry, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2 or idx.shape != (pts.shape[0],):
        raise IcpError("points must be (N, 2) with one landmark index per point")
    if geom.ndim != 2 or geom.shape[1] != ROW_SIZE or kd.shape != (geom.shape[0],):
        raise IcpError("geometry must be (K, 7) with one kind per landmark")
    free = (
        np.zeros(geom.shape[0], dtype=np.bool_) if free_offset is None
        else np.ascontiguousarray(free_offset, dtype=np.bool_)
    )
    if free.shape != (geom.shape[0],):
        raise IcpError("free_offset must have one flag per landmark")
    shape_cov = (
        np.zeros((geom.shape[0], 3)) if shape_covariance is None
        else np.ascontiguousarray(shape_covariance, dtype=np.float64)
    )
    if shape_cov.shape != (geom.shape[0], 3):
        raise IcpError("shape_covariance must be (K, 3), one row per landmark")
    t, phi = _parse_init(init)
    tx, ty, phi, cov, info, cov_bias, e2, n_in, it, converged, used, mean_res = _landmark_gn(
        pts, idx, kd, geom, float(t[0]), float(t[1]), phi, cfg.landmark_iterations,
        _LOSS[cfg.robust_loss], cfg.robust_scale_m, cfg.max_correspondence_m, extent_margin_m,
        cfg.observability_length_m, cfg.min_update_m, np.deg2rad(cfg.min_update_deg),
        cfg.noise_floor_m, cfg.landmark_bias_sigma_m, cfg.landmark_bias_correlation_m, free,
        shape_cov, bool(bias_slope),
    )
    return IcpResult(
        angle=float(phi),
        translation=np.array([tx, ty]),
        rmse=float(np.sqrt(e2 / n_in)) if n_in else float("nan"),
        n_inliers=int(n_in),
        iterations=int(it),
        converged=bool(converged),
        covariance=cov,
        information=info,
        landmarks_used=used,
        landmark_residuals=mean_res,
        bias_covariance=cov_bias,
    )
