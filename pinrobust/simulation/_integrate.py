"""Compiled pieces of the fixed-step integrators and of the per-step recording (numba).

The simulator's loop (:mod:`pinrobust.simulation.run`) is Python (it calls
Pinocchio's ABA and the controller); these kernels fuse the vector arithmetic
between those calls, which as numpy operations would cost more than the
dynamics themselves.

Units: configurations ``q`` [rad or m], velocities ``v``, ``vs`` [rad/s or m/s],
accelerations ``a`` [rad/s² or m/s²], step ``h`` and stage factor ``c`` [s].
All arrays are contiguous float64; the updates are in place.
"""

from __future__ import annotations

import math

import numba as nb

_V = "f8[::1]"


@nb.njit(f"void({_V}, {_V}, {_V}, {_V}, f8, {_V}, {_V})", cache=True)
def stage(q, v, vs, a, c, qo, vo):
    """RK4 stage state: ``qo = q + c·vs``, ``vo = v + c·a`` (Euclidean configuration)."""
    for i in range(q.size):
        qo[i] = q[i] + c * vs[i]
        vo[i] = v[i] + c * a[i]


@nb.njit(f"b1({_V}, {_V}, {_V}, {_V}, {_V}, {_V}, {_V}, {_V}, {_V}, f8)", cache=True)
def rk4_update(q, v, v2, v3, v4, a1, a2, a3, a4, h):
    """``q += h/6 (v + 2v2 + 2v3 + v4)``, ``v += h/6 (a1 + 2a2 + 2a3 + a4)``; False if non-finite."""
    k = h / 6.0
    ok = True
    for i in range(q.size):
        q[i] += k * (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i])
        v[i] += k * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i])
        if not (math.isfinite(q[i]) and math.isfinite(v[i])):
            ok = False
    return ok


@nb.njit(f"void({_V}, {_V}, {_V}, {_V}, {_V})", cache=True)
def rk4_velocity(v, v2, v3, v4, out):
    """``out = (v + 2v2 + 2v3 + v4)/6`` (tangent step of RK4 on a manifold, × h outside)."""
    for i in range(v.size):
        out[i] = (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]) / 6.0


@nb.njit(f"b1({_V}, {_V}, {_V}, f8)", cache=True)
def euler_update(q, v, a, h):
    """Semi-implicit Euler: ``v += h a`` then ``q += h v``; False if non-finite."""
    ok = True
    for i in range(q.size):
        v[i] += h * a[i]
        q[i] += h * v[i]
        if not (math.isfinite(q[i]) and math.isfinite(v[i])):
            ok = False
    return ok


@nb.njit(f"void(f8[:, ::1], i8, {_V}, {_V}, {_V}, {_V}, {_V}, {_V}, b1)", cache=True)
def record(R, k, q, v, u, yd_rows, e, ed, joint):
    """Row ``k`` of the record matrix: ``[q | v | u | e | ė]``.

    With ``joint`` the joint-space error is computed here from ``yd_rows``
    (``[yd, ẏd, ÿd]`` flattened) as ``e = yd − q``, ``ė = ẏd − q̇``; otherwise
    ``e`` and ``ė`` are copied.
    """
    nq, nv, m = q.size, v.size, e.size
    row = R[k]
    for i in range(nq):
        row[i] = q[i]
    o = nq
    for i in range(nv):
        row[o + i] = v[i]
        row[o + nv + i] = u[i]
    o = nq + 2 * nv
    if joint:
        for i in range(m):
            row[o + i] = yd_rows[i] - q[i]
            row[o + m + i] = yd_rows[m + i] - v[i]
    else:
        for i in range(m):
            row[o + i] = e[i]
            row[o + m + i] = ed[i]
