"""numba kernel of the ESKF propagation (the per-IMU-sample hot path).

Layout of the error state per :mod:`.state`: δp 0–2, δv 3–5, δθ 6–8, δb_g 9–11, δb_a 12–14,
then the (constant) map anchors.
The equations are those in :mod:`.eskf`; numpy's per-call overhead on 3×3 and 15×15 arrays
dominated the step, hence one compiled function that works in place.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..frames import GRAVITY_M_S2


@njit(cache=True)
def _exp_so3(x: float, y: float, z: float, out: np.ndarray) -> None:
    angle_sq = x * x + y * y + z * z
    if angle_sq < 1e-16:
        a = 1.0
        b = 0.5
    else:
        angle = math.sqrt(angle_sq)
        a = math.sin(angle) / angle
        b = (1.0 - math.cos(angle)) / angle_sq
    out[0, 0] = 1.0 - b * (y * y + z * z)
    out[0, 1] = -a * z + b * x * y
    out[0, 2] = a * y + b * x * z
    out[1, 0] = a * z + b * x * y
    out[1, 1] = 1.0 - b * (x * x + z * z)
    out[1, 2] = -a * x + b * y * z
    out[2, 0] = -a * y + b * x * z
    out[2, 1] = a * x + b * y * z
    out[2, 2] = 1.0 - b * (x * x + y * y)


@njit(cache=True)
def propagate(
    p: np.ndarray,
    v: np.ndarray,
    R: np.ndarray,
    b_g: np.ndarray,
    b_a: np.ndarray,
    P: np.ndarray,
    F: np.ndarray,
    f: np.ndarray,
    w: np.ndarray,
    dt: float,
    acc_psd: np.ndarray,
    gyro_psd: np.ndarray,
    bg_var: float,
    ba_var: float,
) -> None:
    """One ESKF step of ``dt`` with mean specific force ``f`` and rate ``w`` (B), in place:
    ``p, v, R`` (nominal) and ``P`` (error covariance, (15 + 6 m)² with m map anchors).
    ``F`` is scratch (15, 15) that must hold the identity outside the blocks written here."""
    wx = w[0] - b_g[0]
    wy = w[1] - b_g[1]
    wz = w[2] - b_g[2]
    ax = f[0] - b_a[0]
    ay = f[1] - b_a[1]
    az = f[2] - b_a[2]
    # Mid-step attitude for the mean specific force: a + ½dt (ω × a).
    h = 0.5 * dt
    mx = ax + h * (wy * az - wz * ay)
    my = ay + h * (wz * ax - wx * az)
    mz = az + h * (wx * ay - wy * ax)
    ra = np.empty(3)
    for i in range(3):
        ra[i] = R[i, 0] * mx + R[i, 1] * my + R[i, 2] * mz
    half_dt2 = 0.5 * dt * dt
    for i in range(3):
        a_l = ra[i] - (GRAVITY_M_S2 if i == 2 else 0.0)
        p[i] += v[i] * dt + half_dt2 * a_l
        v[i] += a_l * dt

    # Transition blocks (R at the start of the step).
    for i in range(3):
        F[i, 3 + i] = dt
    # skew(ra)
    s = np.zeros((3, 3))
    s[0, 1] = -ra[2]
    s[0, 2] = ra[1]
    s[1, 0] = ra[2]
    s[1, 2] = -ra[0]
    s[2, 0] = -ra[1]
    s[2, 1] = ra[0]
    for i in range(3):
        for j in range(3):
            F[i, 6 + j] = -half_dt2 * s[i, j]
            F[i, 12 + j] = -half_dt2 * R[i, j]
            F[3 + i, 6 + j] = -dt * s[i, j]
            F[3 + i, 12 + j] = -dt * R[i, j]
            F[6 + i, 9 + j] = -dt * R[i, j]

    # P = F P Fᵀ, exploiting that F is identity plus the blocks above. Map anchors (indices
    # ≥ 15) are constant: only their cross-covariance with the core moves (P_ca ← F P_ca).
    n = F.shape[0]
    m = P.shape[0]
    if m == n:
        FP = F @ P
        P[:, :] = FP @ F.T
    else:
        top = F @ np.ascontiguousarray(P[:n, :])
        core = np.ascontiguousarray(top[:, :n]) @ F.T
        for i in range(n):
            for j in range(n):
                P[i, j] = core[i, j]
            for j in range(n, m):
                P[i, j] = top[i, j]
                P[j, i] = top[i, j]

    # Q: velocity and attitude noise rotated into L, bias random walks.
    for i in range(3):
        for j in range(3):
            qv = 0.0
            qa = 0.0
            for k in range(3):
                qv += R[i, k] * acc_psd[k] * R[j, k]
                qa += R[i, k] * gyro_psd[k] * R[j, k]
            P[3 + i, 3 + j] += qv * dt
            P[6 + i, 6 + j] += qa * dt
    for i in range(3):
        P[9 + i, 9 + i] += bg_var * dt
        P[12 + i, 12 + i] += ba_var * dt

    # Attitude: R ← R Exp(ω dt).
    e = np.empty((3, 3))
    _exp_so3(wx * dt, wy * dt, wz * dt, e)
    out = R @ e
    R[:, :] = out


@njit(cache=True)
def kalman_update(P, H, R, y):  # pragma: no cover - compiled
    """One Joseph-form Kalman update in a single compiled call (numpy's per-call overhead on
    these small matrices cost ~150 µs per laser update).

    Returns ``(dx, P_new, S, K, nis, ok)``: the error-state correction ``K y``, the updated
    and symmetrised covariance, the innovation covariance ``S = H P Hᵀ + R``, the gain
    ``K = P Hᵀ S⁻¹``, the normalised innovation squared ``yᵀ S⁻¹ y``, and False when S is
    singular (nothing else is then meaningful).
    """
    n = P.shape[0]
    PHt = P @ H.T
    # S = HPHᵀ + R
    S = H @ PHt + R
    S = 0.5 * (S + S.T)
    dx = np.zeros(n)
    if np.linalg.cond(S) > 1e14:
        return dx, P, S, np.zeros_like(PHt), np.nan, False
    S_inv = np.linalg.inv(S)
    # NIS = yᵀS⁻¹y
    nis = float(y @ (S_inv @ y))
    # K = PHᵀS⁻¹
    K = PHt @ S_inv
    # δx = K y
    dx = K @ y
    # Joseph form (I − KH) P (I − KH)ᵀ + K R Kᵀ, expanded so that no n×n product is formed:
    # P − K (PHᵀ)ᵀ − (PHᵀ) Kᵀ + K S Kᵀ, with k ≤ 6 rows against n ≈ 40 states.
    KPHt = K @ PHt.T
    P_new = P - KPHt - KPHt.T + K @ S @ K.T
    return dx, 0.5 * (P_new + P_new.T), S, K, nis, True


@njit(cache=True)
def pose_covariance(P, E):  # pragma: no cover - compiled
    """(6, 6) covariance of (position, roll/pitch/yaw) from the error covariance ``P``:
    ``J P Jᵀ`` with ``J`` the identity on δp and ``E = ∂rpy/∂δθ`` on δθ, symmetrised."""
    out = np.empty((6, 6))
    for i in range(3):
        for j in range(3):
            out[i, j] = P[i, j]
            cross = 0.0
            att = 0.0
            for a in range(3):
                cross += P[i, 6 + a] * E[j, a]
                for b in range(3):
                    att += E[i, a] * P[6 + a, 6 + b] * E[j, b]
            out[i, 3 + j] = cross
            out[3 + i, 3 + j] = att
    for i in range(3):
        for j in range(3):
            out[3 + j, i] = out[i, 3 + j]
    return 0.5 * (out + out.T)


@njit(cache=True)
def rotate_attitude_error(P, dtheta):  # pragma: no cover - compiled
    """After injecting an attitude correction ``δθ``: ``P ← G P Gᵀ`` in place, with ``G`` the
    identity except ``G[θ, θ] = I + ½[δθ]×`` (only the attitude rows and columns change)."""
    G = np.eye(3)
    G[0, 1] = -0.5 * dtheta[2]
    G[0, 2] = 0.5 * dtheta[1]
    G[1, 0] = 0.5 * dtheta[2]
    G[1, 2] = -0.5 * dtheta[0]
    G[2, 0] = -0.5 * dtheta[1]
    G[2, 1] = 0.5 * dtheta[0]
    n = P.shape[0]
    rows = np.empty((3, n))
    for i in range(3):
        for j in range(n):
            rows[i, j] = G[i, 0] * P[6, j] + G[i, 1] * P[7, j] + G[i, 2] * P[8, j]
    P[6:9, :] = rows
    cols = np.empty((n, 3))
    for i in range(n):
        for j in range(3):
            cols[i, j] = P[i, 6] * G[j, 0] + P[i, 7] * G[j, 1] + P[i, 8] * G[j, 2]
    P[:, 6:9] = cols


@njit(cache=True)
def split_systematic(H, R, R_sys):  # pragma: no cover - compiled
    """A laser measurement's white part and systematic part in pose components, in one compiled
    call: ``R_white = R − R_sys`` (eigenvalues floored at 1 % of R's smallest diagonal element,
    since R_sys is an estimate), ``pose_cov = H⁺ R_sys H⁺ᵀ`` with ``H⁺ = Hᵀ (H Hᵀ)⁻¹`` (H has
    full row rank: only constrained directions are reported), and H⁺."""
    k = H.shape[0]
    white = 0.5 * ((R - R_sys) + (R - R_sys).T)
    floor = R[0, 0]
    for i in range(k):
        floor = min(floor, R[i, i])
    floor *= 0.01
    lam, vec = np.linalg.eigh(white)
    if lam.min() < floor:
        white = (vec * np.maximum(lam, floor)) @ vec.T
    H_pinv = H.T @ np.linalg.inv(H @ H.T)
    pose_cov = H_pinv @ R_sys @ H_pinv.T
    return white, pose_cov, H_pinv


def warm_up_kernels() -> None:
    """Compile (or load from numba's cache) the kernels a synthetic warm-up run may not reach,
    so that their first real call does not stall a runner."""
    split_systematic(np.eye(3, 6), np.eye(3), 0.5 * np.eye(3))
    pose_covariance(np.eye(15), np.eye(3))
    rotate_attitude_error(np.eye(15), np.zeros(3))
