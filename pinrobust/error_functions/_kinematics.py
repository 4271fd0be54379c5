"""Frame position, Jacobian and J̇q̇ of a chain of 1-DoF joints in one compiled pass (numba).

Getting ``p``, ``J`` and ``J̇q̇`` of one frame out of Pinocchio's Python API
takes six calls (~2.4 µs on the benchmark machine) before the law starts; for
the revolute and prismatic joints of a fixed-base arm the same quantities are a
few hundred flops. This module packs the model's joint placements and axes once
and computes them in one call. It is used only where every joint is supported,
and it is tested against Pinocchio to rounding (``tests/test_error_functions.py``).

Recursion, world frame, parents before children (Pinocchio's order):
``oMj = oM_parent · placement_j · exp(axis_j q_j)``; body angular velocity
``ω_j = ω_p + z_j q̇_j`` (revolute); joint-origin velocity
``ȯ_j = ȯ_p + ω_p × (o_j − o_p)`` (+ ``z_j q̇_j`` prismatic); then, for the
frame point ``p`` on body ``k``, ``J_j = z_j × (p − o_j)`` (revolute) or ``z_j``
(prismatic) for each ancestor ``j``, and
``J̇q̇ = Σ_j q̇_j [ (ω_p(j) × z_j) × (p − o_j) + z_j × (ṗ − ȯ_j) ]`` (revolute),
``Σ_j q̇_j (ω_p(j) × z_j)`` (prismatic).
"""

from __future__ import annotations

import math
from typing import Optional

import numba as nb
import numpy as np
import pinocchio as pin

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}

# columns of the packed model: parent, kind (0 revolute, 1 prismatic), axis (3), R (9), t (3)
NCOL = 17


def pack(model: pin.Model, frame_id: int) -> Optional[tuple[np.ndarray, np.ndarray]]:
    """``(kin, frame)`` arrays for :func:`frame_kinematics`, or ``None`` if a joint is unsupported."""
    n = model.njoints - 1
    kin = np.zeros((n, NCOL))
    for j in range(1, model.njoints):
        joint = model.joints[j]
        name = joint.shortname()
        if joint.nq != 1 or joint.nv != 1 or joint.idx_v != j - 1:
            return None
        if name.startswith("JointModelR") and name[-1] in _AXES and len(name) == len("JointModelRX"):
            kind, axis = 0.0, _AXES[name[-1]]
        elif name == "JointModelRevoluteUnaligned":
            kind, axis = 0.0, tuple(joint.axis)
        elif name.startswith("JointModelP") and name[-1] in _AXES and len(name) == len("JointModelPX"):
            kind, axis = 1.0, _AXES[name[-1]]
        elif name == "JointModelPrismaticUnaligned":
            kind, axis = 1.0, tuple(joint.axis)
        else:
            return None
        placement = model.jointPlacements[j]
        kin[j - 1, 0] = model.parents[j] - 1  # −1: the base
        kin[j - 1, 1] = kind
        kin[j - 1, 2:5] = axis
        kin[j - 1, 5:14] = placement.rotation.reshape(-1)
        kin[j - 1, 14:17] = placement.translation
    f = model.frames[frame_id]
    frame = np.concatenate([[f.parentJoint - 1], f.placement.translation])
    return kin, frame


@nb.njit(cache=True)
def _cross(a, b, out):
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


_V = "f8[::1]"


@nb.njit(f"void({_V}, {_V}, f8[:, ::1], {_V}, f8[:, ::1], {_V}, f8[:, :], {_V})", cache=True)
def frame_kinematics(q, v, kin, frame, scratch, p, J, jdqd):
    """``p`` (3,), ``J`` (3, n) and ``J̇ q̇`` (3,) of the frame, world-aligned.

    ``scratch`` has shape ``(n + 3, 24)``: a row per joint (R, o, z, ω, ȯ) and three
    rows of temporaries (no allocation).
    """
    n = q.size
    t0, t1, t2 = scratch[n], scratch[n + 1], scratch[n + 2]
    Rp, op, wp, odp, o = t0[0:9], t0[9:12], t0[12:15], t0[15:18], t0[18:21]
    R0, z, od, w, d = t1[0:9], t1[9:12], t1[12:15], t1[15:18], t1[18:21]
    E, pd, tmp, tmp2, zdot, zero3 = t2[0:9], t2[9:12], t2[12:15], t2[15:18], t2[18:21], t2[21:24]
    for i in range(3):
        zero3[i] = 0.0
    for j in range(n):
        par = int(kin[j, 0])
        s = scratch[j]
        if par >= 0:
            sp = scratch[par]
            for i in range(9):
                Rp[i] = sp[i]
            for i in range(3):
                op[i] = sp[9 + i]
                wp[i] = sp[15 + i]
                odp[i] = sp[18 + i]
        else:
            for i in range(9):
                Rp[i] = 0.0
            Rp[0] = Rp[4] = Rp[8] = 1.0
            for i in range(3):
                op[i] = wp[i] = odp[i] = 0.0
        # placement: R0 = Rp · R_pl, o = o_p + Rp · t_pl
        for r in range(3):
            for c in range(3):
                acc = 0.0
                for k in range(3):
                    acc += Rp[3 * r + k] * kin[j, 5 + 3 * k + c]
                R0[3 * r + c] = acc
        for r in range(3):
            acc = op[r]
            for k in range(3):
                acc += Rp[3 * r + k] * kin[j, 14 + k]
            o[r] = acc
        a0, a1, a2 = kin[j, 2], kin[j, 3], kin[j, 4]
        for r in range(3):
            z[r] = R0[3 * r] * a0 + R0[3 * r + 1] * a1 + R0[3 * r + 2] * a2
        for i in range(3):
            w[i] = wp[i]
        revolute = kin[j, 1] == 0.0
        if revolute:  # R = R0 · exp(a q) (Rodrigues), ω = ω_p + z q̇
            c, sn = math.cos(q[j]), math.sin(q[j])
            C = 1.0 - c
            E[0] = c + a0 * a0 * C
            E[1] = a0 * a1 * C - a2 * sn
            E[2] = a0 * a2 * C + a1 * sn
            E[3] = a1 * a0 * C + a2 * sn
            E[4] = c + a1 * a1 * C
            E[5] = a1 * a2 * C - a0 * sn
            E[6] = a2 * a0 * C - a1 * sn
            E[7] = a2 * a1 * C + a0 * sn
            E[8] = c + a2 * a2 * C
            for r in range(3):
                for cc in range(3):
                    acc = 0.0
                    for k in range(3):
                        acc += R0[3 * r + k] * E[3 * k + cc]
                    s[3 * r + cc] = acc
            for i in range(3):
                w[i] += z[i] * v[j]
        else:  # prismatic: translate along z
            for i in range(9):
                s[i] = R0[i]
            for i in range(3):
                o[i] += z[i] * q[j]
        # ȯ_j = ȯ_p + ω_p × (o_j − o_p) (+ z q̇ for a prismatic joint)
        for i in range(3):
            d[i] = o[i] - op[i]
        _cross(wp, d, od)
        for i in range(3):
            od[i] += odp[i] + (0.0 if revolute else z[i] * v[j])
            s[9 + i] = o[i]
            s[12 + i] = z[i]
            s[15 + i] = w[i]
            s[18 + i] = od[i]
    # the frame point on body k
    k = int(frame[0])
    sk = scratch[k]
    for r in range(3):
        acc = sk[9 + r]
        for c in range(3):
            acc += sk[3 * r + c] * frame[1 + c]
        p[r] = acc
    for i in range(3):  # ṗ = ȯ_k + ω_k × (p − o_k)
        d[i] = p[i] - sk[9 + i]
    _cross(sk[15:18], d, pd)
    for i in range(3):
        pd[i] += sk[18 + i]
        jdqd[i] = 0.0
    for jj in range(n):
        for i in range(3):
            J[i, jj] = 0.0
    j = k
    while j >= 0:  # ancestors of k, k included
        s = scratch[j]
        par = int(kin[j, 0])
        zj = s[12:15]
        _cross(scratch[par, 15:18] if par >= 0 else zero3, zj, zdot)  # ż_j = ω_p × z_j
        if kin[j, 1] == 0.0:
            for i in range(3):
                d[i] = p[i] - s[9 + i]
            _cross(zj, d, tmp)
            for i in range(3):
                J[i, j] = tmp[i]
            _cross(zdot, d, tmp)
            for i in range(3):
                d[i] = pd[i] - s[18 + i]
            _cross(zj, d, tmp2)
            for i in range(3):
                jdqd[i] += v[j] * (tmp[i] + tmp2[i])
        else:
            for i in range(3):
                J[i, j] = zj[i]
                jdqd[i] += v[j] * zdot[i]
        j = par


@nb.njit(cache=True)
def fill_error(p, J, jdqd, v, yd, yd_dot, yd_ddot, idx, e, e_dot, jac, g):
    """``e = yd − p[idx]``, ``ė = ẏd − J q̇``, ``D1E0 = −J``, ``g = ÿd − (J̇q̇)[idx]`` (``idx`` as floats)."""
    n = v.size
    for r in range(idx.size):
        a = int(idx[r])
        e[r] = yd[r] - p[a]
        s = 0.0
        for j in range(n):
            s += J[a, j] * v[j]
            jac[r, j] = -J[a, j]
        e_dot[r] = yd_dot[r] - s
        g[r] = yd_ddot[r] - jdqd[a]


def pack_flat(kin: np.ndarray, frame: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """One flat buffer ``[n, m, kin, frame, idx, scratch, pj]`` for :func:`frame_error_flat`.

    ``pj`` receives ``J`` (rows 0–2), ``p`` (row 3) and ``J̇q̇`` (row 4).
    """
    n, m = kin.shape[0], idx.size
    width = max(3, n)
    size = 2 + n * NCOL + 4 + m + (n + 3) * 24 + 5 * width
    buf = np.zeros(size)
    buf[0], buf[1] = n, m
    o = 2
    buf[o : o + n * NCOL] = kin.reshape(-1)
    o += n * NCOL
    buf[o : o + 4] = frame
    o += 4
    buf[o : o + m] = idx
    return buf


@nb.njit(cache=True)
def frame_error_flat(q, v, yd, yd_dot, yd_ddot, fbuf, e, e_dot, jac, g):
    """Frame kinematics and the error terms, every model array unpacked from one flat buffer (:func:`pack_flat`)."""
    n, m = int(fbuf[0]), int(fbuf[1])
    width = max(3, n)
    o = 2
    kin = fbuf[o : o + n * NCOL].reshape((n, NCOL))
    o += n * NCOL
    frame = fbuf[o : o + 4]
    o += 4
    idxf = fbuf[o : o + m]
    o += m
    scratch = fbuf[o : o + (n + 3) * 24].reshape((n + 3, 24))
    o += (n + 3) * 24
    pj = fbuf[o : o + 5 * width].reshape((5, width))
    J = pj[0:3, 0:n]
    p = pj[3, 0:3]
    jdqd = pj[4, 0:3]
    frame_kinematics(q, v, kin, frame, scratch, p, J, jdqd)
    fill_error(p, J, jdqd, v, yd, yd_dot, yd_ddot, idxf, e, e_dot, jac, g)
