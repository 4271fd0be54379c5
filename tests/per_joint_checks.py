"""Period-by-period evaluation of §13's labelled steps (Theorem 3, docs/sampled-data-certificate-draft.md).

Given one zero-order-hold run of :class:`pinrobust.SampledRobustTracking` (joint space, Φ = Cholesky, uniform σ, ω,
exact measurements), a Theorem 2 certificate and A6 constants (:class:`pinrobust.per_joint_certificate.
PerJointConstants`), :func:`evaluate_per_joint` recomputes at every control period (and, for statements about
``t ∈ [t_k, t_k + h]``, at every integrator sub-step) the quantities of §13 — ``τ*_k``, ``z_k``, ``δτ(t)``, the
frozen-frame ``P_k`` — and records each identity's residual and each inequality's worst ratio (``≤ 1``: held), in
:class:`certificate_checks.Report`.

:func:`run_constants` gives A6 stand-ins from the run itself (the run's plant, maxima along the run): with them
every inequality is tested close to where it is tight, which checks the proof's algebra; with a proven certificate
and estimated A6 (``pinrobust.studies.per_joint.grid_constants``) the same checks test the bound a user gets.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import pinrobust as pr
from certificate_checks import ATOL, Report, _simpson_weights, _spec, _sym, _trap_weights
from pinrobust.per_joint_certificate import PerJointConstants, refine_per_joint


def _trajectory(robot, plant, ref, res, disturbance):
    """Per sub-step: M̂, M, N̂, N + D, D, and ÿd, yd⃛ (a Sinusoid's closed form)."""
    tplant = plant if isinstance(plant, pr.TruePlant) else pr.TruePlant.exact(plant)
    mn, dn = robot.model, robot.model.createData()
    mt, dtr = tplant.model, tplant.model.createData()
    t, q, v = res.t, res.q, res.v
    T = len(t)

    def D(j):
        d = tplant.disturbance(t[j], q[j], v[j])
        return d + disturbance(t[j], q[j], v[j]) if disturbance is not None else d

    out = {
        "Mh": np.array([_sym(pin.crba(mn, dn, q[j])) for j in range(T)]),
        "Mt": np.array([_sym(pin.crba(mt, dtr, q[j])) for j in range(T)]),
        "Nh": np.array([pin.nonLinearEffects(mn, dn, q[j], v[j]).copy() for j in range(T)]),
        "D": np.array([D(j) for j in range(T)]),
    }
    out["Nt"] = np.array([pin.nonLinearEffects(mt, dtr, q[j], v[j]).copy() for j in range(T)]) + out["D"]
    arg = ref._w[None, :] * t[:, None] + ref.phase[None, :]
    out["ydd"] = -ref.amplitude * ref._w ** 2 * np.sin(arg)
    out["yddd"] = -ref.amplitude * ref._w ** 3 * np.cos(arg)
    out["models"] = (mn, dn, mt, dtr)
    return out


def run_constants(robot, plant, ref, res, disturbance=None, step: float = 1e-6) -> PerJointConstants:
    """A6 stand-ins from the run (``source="run maxima"``): its own plant, maxima over the recorded sub-steps of
    ``|(M̂⁻¹(ΔMÿd + ΔN))_i|``, ``|(Mÿd + N + D)_i|``, and of the model error's whitened derivatives (central
    differences of CRBA, step 1e-6 rad: error ~1e-10 of |M|; RNEA derivatives; ``∂_tD`` by differences of the
    recorded disturbance, which must depend on t only — 0 for a constant one)."""
    tr = _trajectory(robot, plant, ref, res, disturbance)
    mn, dn, mt, dtr = tr["models"]
    q, v, n = res.q, res.v, robot.nv
    dM = tr["Mt"] - tr["Mh"]
    dN = tr["Nt"] - tr["Nh"]
    T0 = np.abs(np.linalg.solve(tr["Mh"], (np.einsum("jab,jb->ja", dM, tr["ydd"]) + dN)[..., None])[..., 0]).max(0)
    Tu = np.abs(np.einsum("jab,jb->ja", tr["Mt"], tr["ydd"]) + tr["Nt"]).max(0)
    zero = np.zeros(n)
    dW = dNq = dNv = dNt = 0.0
    Lc = np.linalg.cholesky(tr["Mh"])
    for j in range(len(res.t)):
        Li = np.linalg.inv(Lc[j])
        aq, av, _ = pin.computeRNEADerivatives(mn, dn, q[j], v[j], zero)
        aq, av = aq.copy(), av.copy()
        bq, bv, _ = pin.computeRNEADerivatives(mt, dtr, q[j], v[j], zero)
        dNq = max(dNq, _spec(Li @ (bq - aq)))
        dNv = max(dNv, _spec(Li @ (bv - av) @ Li.T))
        blocks = []
        for i in range(n):
            w = np.zeros(n)
            w[i] = step
            qu, qd = pin.integrate(mn, q[j], w), pin.integrate(mn, q[j], -w)
            up = _sym(pin.crba(mt, dtr, qu)) - _sym(pin.crba(mn, dn, qu))
            down = _sym(pin.crba(mt, dtr, qd)) - _sym(pin.crba(mn, dn, qd))
            blocks.append(Li @ ((up - down) / (2 * step)) @ Li.T)
        dW = max(dW, _spec(np.concatenate(blocks, axis=1)))
    if np.any(tr["D"] != 0):  # the whole recorded disturbance, the plant's and the extra one (functions of t only)
        dD = np.diff(tr["D"], axis=0) / np.diff(res.t)[:, None]
        dNt = float(max(np.linalg.norm(np.linalg.solve(Lc[j], dD[j])) for j in range(len(dD))))
    return PerJointConstants(T0=T0, Tu=Tu, ell_dW=dW, ell_dNq=dNq, ell_dNv=dNv, ell_dNt=dNt, source="run maxima")


def evaluate_per_joint(robot, plant, ref, res, cert, constants: PerJointConstants, disturbance=None) -> Report:
    """Evaluate E4's integral form E5, E6, I28–I36 (I36 as the transient comparison) and C7, C10, C11 along ``res`` (see the module docstring).

    The run must start inside Theorem 2's box with every step unsaturated (C7: checked), e.g. at rest on the
    reference; ``cert`` is the Theorem 2 certificate, ``constants`` the A6 bounds to test against."""
    rep = Report()
    pb = refine_per_joint(cert, constants)
    for label, (lhs, rhs) in pb.conditions.items():
        rep.ineq(label, lhs, rhs, slack=0.0, atol=0.0)
    if not pb.holds:
        return rep
    v = pb.values
    h, th = cert.period, cert.layer
    sig, om = cert.sigma, cert.omega
    alpha, ez = v["alpha"], v["ez"]
    tr = _trajectory(robot, plant, ref, res, disturbance)
    dt = res.dt
    P = int(round(h / dt))
    assert abs(P * dt - h) < 1e-12 and P % 2 == 0, "the checks integrate one period with Simpson's rule"
    t, q, e, ed, u = res.t, res.q, res.e, res.e_dot, res.u
    K = (len(t) - 1) // P
    rep.periods = K
    n = robot.nv
    mn, dn, mt, dtr = tr["models"]
    Mh, Mt, Nh, Nt, D = tr["Mh"], tr["Mt"], tr["Nh"], tr["Nt"], tr["D"]
    s = ed - sig * e
    U = tr["ydd"] + (sig ** 2 + om ** 2) * e - 2 * sig * ed  # the kernel's U of the state at every sub-step
    Lc = np.linalg.cholesky(Mh)
    tau_l = h + th

    def tau_star(j):  # ΔM(q)U + ΔN at sub-step j (the plant's torque error at the law's acceleration)
        return (Mt[j] - Mh[j]) @ U[j] + Nt[j] - Nh[j]

    Zs = np.zeros(K + 1)
    zs = []
    for k in range(K + 1):
        j = P * k
        zs.append(s[j] - tau_l * np.linalg.solve(Mh[j], tau_star(j)))
        Zs[k] = np.linalg.norm(Lc[j].T @ zs[-1])
    wS, wT = _simpson_weights(P, dt), _trap_weights(P, dt)
    theta = dt * np.arange(P + 1)
    kern = np.exp(sig * (h - theta))
    m_root = np.sqrt(cert.constants.m)
    for k in range(K):
        j0, j1 = P * k, P * k + P
        L0 = Lc[j0]
        Li = np.linalg.inv(L0)
        z0, Z0 = zs[k], Zs[k]
        rates = pb.rates(Z0)
        # E6: u_k = M_kU_k + N_k + D_k + α M̂_k z_k — algebraically the unsaturated law u_k = N̂_k + M̂_k(U_k + αs_k), so
        # against the recorded torque it also confirms that the step was unsaturated (C7's claim)
        idt = Mt[j0] @ U[j0] + Nt[j0]
        scale = 1 + np.abs(u[j0]).max()
        rep.ident("E6 u_k = M_k U_k + N_k + D_k + alpha Mh_k z_k (an unsaturated step)",
                  np.abs(idt + alpha * Mh[j0] @ z0 - u[j0]).max(), 1e-9 * scale, k)
        # sub-step quantities of the period: δτ(t), the true q̈ under u_k (left limit at t_{k+1}), U̇
        js = range(j0, j1 + 1)
        dtau = np.array([Mt[j] @ U[j0] + Nt[j] - idt for j in js])
        qdd = np.array([pin.aba(mt, dtr, q[j], res.v[j], u[j0] - D[j]) for j in js])
        Udot = tr["yddd"][j0:j1 + 1] + (sig ** 2 + om ** 2) * ed[j0:j1 + 1] - 2 * sig * (tr["ydd"][j0:j1 + 1] - qdd)
        Mt_inv = np.linalg.inv(Mt[j0:j1 + 1])
        # E5 by Simpson (tolerance 2|Simpson − trapezoid| + rounding, as E3)
        integrand = (-om ** 2 * e[j0:j1 + 1] + (U[j0:j1 + 1] - U[j0]) + np.einsum("jab,jb->ja", Mt_inv, dtau))
        fS, fT = (wS * kern) @ integrand, (wT * kern) @ integrand
        PS, PT = np.einsum("j,jab->ab", wS * kern, Mt_inv), np.einsum("j,jab->ab", wT * kern, Mt_inv)
        m0 = np.linalg.solve(Mh[j0], tau_star(j0))
        m1 = np.linalg.solve(Mh[j1], tau_star(j1))
        tail = -tau_l * ((1 - ez) * m0 + (m1 - m0))
        pred = (ez * np.eye(n) - alpha * PS @ Mh[j0]) @ z0 + fS + tail
        predT = (ez * np.eye(n) - alpha * PT @ Mh[j0]) @ z0 + fT + tail
        rep.ident("E5 z_k+1 = (e^-z - alpha P_k Mh_k) z_k + int(...) - (h+theta)[...]",
                  np.linalg.norm(pred - zs[k + 1]), 2 * np.linalg.norm(pred - predT) + 1e-10 * (1 + np.abs(z0).max()), k)
        # I28: the homogeneous part contracts by λ_u in the frame L_k
        Hk = ez * np.eye(n) - alpha * L0.T @ PS @ Mh[j0] @ Li.T
        rep.ineq("I28 |e^-z I - alpha L_k^T P_k Mh_k L_k^-T| <= lam_u", _spec(Hk), v["lam_u"], k, slack=1e-6)
        # I29–I31 at every sub-step
        for i, j in enumerate(js):
            tau = i * dt
            if i:  # at τ = 0 both sides are 0
                rep.ineq("I29 |L_k^-1 dtau(t)| <= tau nu_delta", np.linalg.norm(Li @ dtau[i]), tau * rates["nu_delta"], k)
            rep.ineq("I30 |L_k^T qdd| <= Q_s", np.linalg.norm(L0.T @ qdd[i]), rates["Q_s"], k)
            rep.ineq("I31 |L_k^T U'| <= U'_s", np.linalg.norm(L0.T @ Udot[i]), rates["U_s"], k)
        # I32, I33
        rep.ineq("I32 |L_k^T (Mh_k+1^-1 tau*_k+1 - Mh_k^-1 tau*_k)| <= h nu_tau", np.linalg.norm(L0.T @ (m1 - m0)),
                 h * rates["nu_tau"], k)
        rep.ineq("I33 Z_k+1 <= g(lam_u Z_k + D_Z(Z_k))", Zs[k + 1], pb.next_Z(Z0), k)
        # I34 at the sample and over the period, per joint; I35 per joint
        at_sample = tau_l * v["T"] + m_root * Z0
        i = int(np.argmax(np.abs(s[j0]) / at_sample))
        rep.ineq("I34 |s_k,i| <= (h+theta)T_i + sqrt(m_i) Z_k", abs(s[j0, i]), at_sample[i], k)
        S_hat = pb.S_hat(Z0)
        sp = np.abs(s[j0:j1 + 1]).max(0)
        i = int(np.argmax(sp / S_hat))
        rep.ineq("I34 sup_period |s_i| <= S^_i(Z_k)", sp[i], S_hat[i], k)
        tb = pb.torque_bound(Z0)
        if tb is not None:
            i = int(np.argmax(np.abs(u[j0]) / tb))
            rep.ineq("I35 |u_k,i| <= T^u_i + ... + alpha sqrt(M_ii) Z_k", abs(u[j0, i]), tb[i], k)
    # Theorem 3 end to end: the comparison from Z̄_0 = |x_0| + (h + θ)T_w and |e(0)| dominates the run (I36)
    comp = pb.comparison(pb.start_Z(np.linalg.norm(Lc[0].T @ s[0])), np.abs(e[0]), K)
    for k in range(K):
        rep.ineq("I36 Z_k <= Zbar_k", Zs[k], comp["Z"][k], k)
        bmax = np.maximum(comp["b"][k], comp["b"][k + 1])
        ep = np.abs(e[P * k:P * k + P + 1]).max(0)
        i = int(np.argmax(ep / bmax)) if np.all(bmax > 0) else int(np.argmax(ep))
        rep.ineq("Theorem 3 transient |e_i(t)| <= b~_i(t)", ep[i], bmax[i], k, atol=ATOL)
    rep.certificate = cert
    rep.per_joint = pb
    rep.Z = Zs
    return rep

