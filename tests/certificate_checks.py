"""Period-by-period evaluation of the labelled steps of docs/sampled-data-certificate-draft.md.

Given one zero-order-hold run of :class:`pinrobust.SampledRobustTracking` (joint space, Φ = Cholesky,
uniform σ < 0, ω > 0, thin layer), :func:`evaluate` recomputes, at every integrator sub-step of every
control period, the quantities the draft's lemmas talk about (frozen frame ``L_k``, ``B(t)``, ``R(t)``,
the forcing ``r`` and its four parts, ``x̃``, ``ξ``, ...) and records, for every labelled identity the
residual and for every labelled inequality the worst ratio ``lhs / rhs`` (≤ 1 means it held).

What this checks is the *proof's steps along the run*, not the certificate: every constant that the
draft defines as a sup (or inf) over the tube 𝒯 (A5: ℓ, ℓ', m_i, ℓ_M, ℓ_Nq, ℓ_Nv, ψ̂_N, ψ̌, the
Lipschitz constant of ψ_N, Ē, Ē_d, A, J) is replaced by its maximum (minimum) *along this run*, and
every "sup over a period" by the max over the recorded sub-steps. That is the draft's gap G5; a
rigorous certificate needs interval bounds instead.

The true model error uses the plant's own inertias and disturbance (``TruePlant.disturbance``) plus the
caller's extra disturbance ``D(t, q, q̇)``, which must be a pure function of its arguments (the
adversaries of :mod:`pinrobust.uncertainty.adversaries`, except ``AgainstK2``, which reads the
controller's last step).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

import pinrobust as pr
from pinrobust.sampled_certificate import TubeConstants, certify_sampled

#: Default relative slack of an inequality check ``lhs ≤ rhs (1 + slack) + atol``. The run is RK4 at
#: dt = 1e-4 s, whose local error is ~1e-12 of the state; the draft's near-equalities (I4, I13, I12♯,
#: I1 on a vertex plant, I11's saturated branch) come within ~3e-7 of equality (§8 and the review), so
#: 1e-6 is the smallest slack that rounding-plus-integration error cannot eat, and still far below any
#: real violation (a broken law moves the ratios by O(1), see test_broken_law_is_detected).
SLACK = 1e-6
#: Absolute slack [units of the compared quantity], for bounds whose right side can be 0 (x_k = 0 at a
#: start on the reference): ~1e3 × double rounding of quantities of size ≤ 10.
ATOL = 1e-12


@dataclass
class Worst:
    """Worst case of one labelled item over all periods."""

    kind: str  # "ineq" or "ident"
    ratio: float = 0.0  # inequalities: max lhs/rhs; identities: max residual/tolerance
    lhs: float = 0.0
    rhs: float = 0.0
    period: int = -1
    count: int = 0


@dataclass
class Report:
    items: dict = field(default_factory=dict)
    constants: dict = field(default_factory=dict)
    periods: int = 0
    saturated: int = 0

    def ineq(self, label: str, lhs: float, rhs: float, k: int = -1, slack: float = SLACK, atol: float = ATOL):
        """Record ``lhs ≤ rhs``; the stored ratio is normalised so that ≤ 1 means it held with the slack."""
        lhs, rhs = float(lhs), float(rhs)
        w = self.items.setdefault(label, Worst("ineq"))
        w.count += 1
        bound = rhs * (1 + slack) + atol
        r = lhs / bound if bound > 0 else (0.0 if lhs <= 0 else math.inf)
        raw = lhs / rhs if rhs > 0 else (0.0 if lhs <= atol else math.inf)
        if r > w.ratio or w.period < 0:
            w.ratio, w.lhs, w.rhs, w.period = r, lhs, rhs, k
            w.raw = raw

    def ident(self, label: str, residual: float, tol: float, k: int = -1):
        """Record an identity residual against its tolerance (ratio ≤ 1 means it held)."""
        w = self.items.setdefault(label, Worst("ident"))
        w.count += 1
        r = float(residual) / float(tol)
        if r > w.ratio or w.period < 0:
            w.ratio, w.lhs, w.rhs, w.period = r, float(residual), float(tol), k

    def failures(self):
        return {k: v for k, v in self.items.items() if not v.ratio <= 1.0}

    def table(self) -> str:
        rows = []
        for k, v in self.items.items():
            raw = getattr(v, "raw", v.ratio)
            rows.append(f"{k:44s} {v.kind:5s} worst {raw:.9f} (lhs {v.lhs:.4g}, rhs/tol {v.rhs:.4g}, k={v.period}, n={v.count})")
        return "\n".join(rows)


def _sym(M):
    return np.triu(M) + np.triu(M, 1).T


def _spec(M):
    return float(np.linalg.norm(M, 2))


def _simpson_weights(n: int, dt: float) -> np.ndarray:
    """Composite Simpson weights on n+1 equally spaced points (n even)."""
    w = np.ones(n + 1)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    return w * dt / 3.0


def _trap_weights(n: int, dt: float) -> np.ndarray:
    w = np.ones(n + 1) * dt
    w[0] = w[-1] = dt / 2
    return w


def _box_checks(rep: Report, cert, Xs, Xis, t, e, ed, P: int, K: int, sig: float) -> None:
    """I18–I21 and C1–C6 of the certificate ``cert`` (a :class:`SampledCertificate`) along the run."""
    m_i = cert.constants.m
    for label, (lhs, rhs) in cert.conditions.items():  # strict sign conditions: lhs ≤ 0 is ratio 0, a violation inf
        rep.ineq(label, max(lhs, 0.0) if rhs == 0.0 else lhs, rhs, slack=0.0, atol=0.0)
    if not cert.holds:  # no box (C4 or C5 fails): the failed conditions above fail the test
        return
    # ---- I18/I19: the comparison trajectory from the initial state dominates the run ----
    comp = cert.comparison(Xs[0], Xis[0], e[0], K)
    for k in range(K):
        rep.ineq("I18 |x_k| <= X_k (comparison)", Xs[k], comp["X"][k], k)
        rep.ineq("I18 |L_k^T e_k| <= Xi_k (comparison)", Xis[k], comp["Xi"][k], k)
        S = np.sqrt(m_i) * comp["Y"][k]
        bmax = np.maximum(comp["b"][k], comp["b"][k + 1])
        ep = np.abs(e[P * k:P * k + P + 1])
        ii = np.unravel_index(np.argmax(ep / bmax), ep.shape)
        rep.ineq("I18 |e_i(t)| <= b_i(t)", ep[ii], bmax[ii[1]], k)
        rep.ineq("I19 |e(t)| <= B_e(t)", np.linalg.norm(ep, axis=1).max(), np.linalg.norm(bmax), k)
        rep.ineq("I19 |e'(t)| <= B_edot(t)", np.linalg.norm(ed[P * k:P * k + P + 1], axis=1).max(),
                 np.linalg.norm(S + abs(sig) * bmax), k)
    # ---- I20/I21, and C6 at the 1 % larger box B∞(0.01) (Theorem 2; review finding 1) ----
    Xinf, Xiinf = cert.X_inf, cert.Xi_inf
    TX, TXi = cert.T(Xinf, Xiinf)
    rep.ident("I20 T(X_inf, Xi_inf) = (X_inf, Xi_inf)", max(abs(TX - Xinf) / Xinf, abs(TXi - Xiinf) / Xiinf), 1e-12)
    rep.ineq("C6(1%) eps_max >= 0.01", 0.01, cert.eps_max(), slack=0.0, atol=0.0)
    if Xs[0] <= Xinf and Xis[0] <= Xiinf:  # (I21) needs a start inside B∞
        env = np.exp(sig * t)[:, None] * np.abs(e[0]) + (1 - np.exp(sig * t))[:, None] * cert.ultimate
        with np.errstate(divide="ignore", invalid="ignore"):  # env = 0 only where e = 0 (t = 0, on-reference start)
            ratio = np.where(env[:P * K + 1] > 0, np.abs(e[:P * K + 1]) / env[:P * K + 1], 0.0)
        j, i = np.unravel_index(np.argmax(ratio), ratio.shape)
        rep.ineq("I21 |e_i(t)| <= e^st|e_i(0)| + (1-e^st) b_i,inf", abs(e[j, i]), env[j, i], j // P)


def evaluate(robot: pr.Robot, plant, unc: pr.Uncertainty, ref: pr.Sinusoid, res, sigma: float, omega: float,
             h: float, disturbance=None, law_phi=None, layer: float = 0.0, per_joint_noise: bool = False) -> Report:
    """Evaluate E1–E3, I1–I21 (and §0's law, C1–C6) along ``res``; see the module docstring.

    ``layer`` is the law's boundary layer θ [s] (``SampledRobustTracking(theta=)``; 0: the thin layer): its robust
    term is ``α_k s_k`` with ``α_k = min(1/(h + θ), c_k/|x_k|)``, and Lemma 5's ``min(X, c_k h)`` becomes
    ``min(λX, c_k h)``, ``λ = h/(h + θ)``.

    ``law_phi`` is the law's Φ (default ``Cholesky()``): the law's own ``‖L_k‖`` (in its radius c̃_k, §0's torque) is
    evaluated as its ``inv_norm``, i.e. as the kernel does (the default certified upper bound on √λ_max(M̂)); the
    proof's true-state ψ_k, c_k, ψ⁺_k (I6a, I9, I23) use the spectral ‖L_k‖₂, which the law's norm bounds from above
    (§11: then I23ᵖ holds for any such norm).

    A run with velocity measurement noise (``res.velocity_noise``, §10 of the draft) is evaluated with the law fed
    the measured state: §0 with ``(q_k, q̇_k + n_k)``, E2 with ``r + r_n``, and the noise's own steps (I22–I25); the
    certificate is computed for ``ε_v = max_k |n_k|``. Its run stand-ins then cover the measured states too
    (Ē_d, ψ̂_N, ψ̌_N, ℓ_Nv), and ℓ_ψv is the run's largest ``|ψ_N(q_k, q̇_k + n_k) − ψ_N(q_k, q̇_k)| / |L_kᵀn_k|``
    (like ``ell_psi_t``, a stand-in: it makes I23's ψ part an equality at the worst sample, not a test of it).

    With position noise too (``res.position_noise``, §11) the law is fed ``(q_k + δ_k, q̇_k + n_k)``: §0 with M̂, N̂,
    ψ_N and ``‖L̃_k‖`` at the measured position, E2 with §11's ``r_n`` (the frame ``R̃_k = L_k⁻¹M̂(q̃_k)L_k⁻ᵀ``), I26 and
    the ⁿ steps with ``g_q``; the certificate for ``ε_q = max_k |δ_k|``. The stand-ins then also cover the measured
    positions (Ē, ℓ, ℓ_W, ℓ_Nq, ℓ_Nv at the samples), and ℓ_ψq is the run's largest
    ``|ψ_N(q̃_k, ṽ_k) − ψ_N(q_k, ṽ_k)| / |δ_k|`` (a stand-in like ℓ_ψv).

    ``per_joint_noise``: the certificate is computed for the run's per-joint bounds ``max_k |n_k,i|``, ``max_k |δ_k,i|``
    (§12) instead of the Euclidean ones, with the run's ``max M̂_ii`` (true and measured points) as ``M_diag``.
    """
    law_phi = pr.phi.Cholesky() if law_phi is None else law_phi
    rep = Report()
    sig, om = float(sigma), float(omega)
    r0, gam = unc.r0, unc.gamma
    a_m, b_m = unc.mass_interval  # −a M̂ ⪯ ΔM ⪯ b M̂ (A2); (r0, r0) unless the set knows them
    zeta = (1 - r0) / (1 - a_m)  # (I7): ‖(I + L⁻¹ΔML⁻ᵀ)⁻¹‖ ≤ 1/(1 − a) against the law's ψ_N = ψ̄_N/(1 − r0)
    k0 = r0 / (1 - r0)
    z = abs(sig) * h
    beta = (1 - math.exp(-z)) / z
    ez = math.exp(-z)
    q2 = (h * beta * om) ** 2
    phi = lambda tau: (1 - math.exp(-abs(sig) * tau)) / abs(sig)  # noqa: E731
    dt = res.dt
    P = int(round(h / dt))
    assert abs(P * dt - h) < 1e-12 and P % 2 == 0, "the checks integrate one period with Simpson's rule"
    t, q, v, e, ed, u = res.t, res.q, res.v, res.e, res.e_dot, res.u
    T, n = len(t), robot.nv
    K = (T - 1) // P  # periods whose end state t_{k+1} is recorded
    rep.periods = K
    tplant = plant if isinstance(plant, pr.TruePlant) else pr.TruePlant.exact(plant)
    mn, dn = robot.model, robot.model.createData()
    mt, dtr = tplant.model, tplant.model.createData()
    a0 = np.zeros(n)

    def D(j):
        d = tplant.disturbance(t[j], q[j], v[j])
        if disturbance is not None:
            d = d + disturbance(t[j], q[j], v[j])
        return d

    # ---- per sub-step quantities (independent of the period) ----
    Mh = np.array([_sym(pin.crba(mn, dn, q[j])) for j in range(T)])
    Mt = np.array([_sym(pin.crba(mt, dtr, q[j])) for j in range(T)])
    Nh = np.array([pin.nonLinearEffects(mn, dn, q[j], v[j]).copy() for j in range(T)])
    Dj = np.array([D(j) for j in range(T)])
    dN = np.array([pin.nonLinearEffects(mt, dtr, q[j], v[j]) for j in range(T)]) + Dj - Nh  # ΔN = N + D − N̂
    psiN = np.array([unc.psi_n_bar_at(q[j], v[j], t[j]) for j in range(T)]) / (1 - r0)
    # velocity measurement noise (held per period; zero without): the law saw (q_k, q̇_k + n_k)
    noise = np.zeros((T, n)) if res.velocity_noise is None else np.asarray(res.velocity_noise)
    eps_v = float(np.linalg.norm(noise, axis=1).max())
    vm = v + noise
    # position measurement noise (§11; zero without): the law saw q_k + δ_k (joint space, Euclidean)
    delta = np.zeros((T, n)) if getattr(res, "position_noise", None) is None else np.asarray(res.position_noise)
    eps_q = float(np.linalg.norm(delta, axis=1).max())
    qm = q + delta
    noisy = bool(eps_v or eps_q)
    psiN_v = np.array([unc.psi_n_bar_at(q[j], vm[j], t[j]) for j in range(T)]) / (1 - r0) if eps_v else psiN
    psiN_m = np.array([unc.psi_n_bar_at(qm[j], vm[j], t[j]) for j in range(T)]) / (1 - r0) if eps_q else psiN_v
    Nh_m = np.array([pin.nonLinearEffects(mn, dn, qm[j], vm[j]).copy() for j in range(T)]) if noisy else Nh
    # the law's M̂, its Cholesky factor and ‖L̃_k‖ at the measured position (the true ones without position noise)
    Mh_m = np.array([_sym(pin.crba(mn, dn, qm[j])) for j in range(T)]) if eps_q else None
    refs = [ref(t[j]) for j in range(T)]
    ydd = np.array([r_[2] for r_ in refs])
    arg = ref._w[None, :] * t[:, None] + ref.phase[None, :]
    yddd = -ref.amplitude * ref._w ** 3 * np.cos(arg)
    U = ydd + (sig ** 2 + om ** 2) * e - 2 * sig * ed  # kernel's R_U (joint space)
    s = ed - sig * e
    Lc = np.linalg.cholesky(Mh)
    evh = np.linalg.eigvalsh(Mh)
    nLt = np.array([law_phi.inv_norm(M) for M in Mh])
    assert np.all(nLt >= np.sqrt(evh[:, -1]) * (1 - 1e-12)), "the law's ‖L_k‖ must bound √λ_max(M̂_k) from above"
    if eps_q:
        Lc_m = np.linalg.cholesky(Mh_m)
        nLt_m = np.array([law_phi.inv_norm(M) for M in Mh_m])
    else:
        Mh_m, Lc_m, nLt_m = Mh, Lc, nLt
    Minv_d = np.array([np.diag(np.linalg.inv(M)) for M in Mh])
    # whitened tube quantities at every sub-step (A5): the rate of M̂ along the motion in its own metric,
    # ‖L⁻¹ (∂M̂/∂q · q̇) L⁻ᵀ‖, and A5's sup over all directions w, bounded by ‖[L⁻¹∂_jM̂L⁻ᵀ]_j‖ (the n × n²
    # concatenation, as pinrobust.sampled_tube proves it; a rate along the run's own q̇ alone would make I2b a
    # tautology); central differences, ε = 1e-6 (error ~1e-10 of |M̂|). And the whitened RNEA derivatives
    # ‖L⁻¹ ∂N̂/∂q‖, ‖L⁻¹ ∂N̂/∂q̇ L⁻ᵀ‖ (at q̈ = 0).
    Linv = np.linalg.inv(Lc)
    rateW, supW = np.zeros(T), np.zeros(T)
    lNq_t, lNv_t = np.zeros(T), np.zeros(T)
    unit = np.eye(n)
    for j in range(T):
        dq_, dv_, _ = pin.computeRNEADerivatives(mn, dn, q[j], v[j], a0)
        lNq_t[j], lNv_t[j] = _spec(Linv[j] @ dq_), _spec(Linv[j] @ dv_ @ Linv[j].T)
        if eps_v:  # ∂N̂/∂q̇ is affine in q̇, so its norm on the segment to the measured velocity peaks at an end
            dv_m = pin.computeRNEADerivatives(mn, dn, q[j], vm[j], a0)[1]
            lNv_t[j] = max(lNv_t[j], _spec(Linv[j] @ dv_m @ Linv[j].T))
        if eps_q and j % P == 0:  # (§11) the whitened derivatives at the measured state too, in its own frame
            dq_m, dv_m, _ = pin.computeRNEADerivatives(mn, dn, qm[j], vm[j], a0)
            Lim = np.linalg.inv(Lc_m[j])
            lNq_t[j] = max(lNq_t[j], _spec(Lim @ dq_m))
            lNv_t[j] = max(lNv_t[j], _spec(Lim @ dv_m @ Lim.T))
            dMm = np.array([(_sym(pin.crba(mn, dn, qm[j] + 1e-6 * w)) - _sym(pin.crba(mn, dn, qm[j] - 1e-6 * w)))
                            / 2e-6 for w in unit])
            supW[j] = max(supW[j], _spec(np.transpose(np.einsum("ab,jbc,dc->jad", Lim, dMm, Lim), (1, 0, 2))
                                         .reshape(n, n * n)))
        dMj = np.array([(_sym(pin.crba(mn, dn, q[j] + 1e-6 * w)) - _sym(pin.crba(mn, dn, q[j] - 1e-6 * w))) / 2e-6
                        for w in unit])
        Aj = np.einsum("ab,jbc,dc->jad", Linv[j], dMj, Linv[j])
        rateW[j] = _spec(np.tensordot(v[j], Aj, 1))
        supW[j] = _spec(np.transpose(Aj, (1, 0, 2)).reshape(n, n * n))
    lW = float(supW.max())

    # ---- true accelerations under the held torque of each period (left limit at t_{k+1}) ----
    qdd = np.zeros((K, P + 1, n))
    for k in range(K):
        j0 = P * k
        for i in range(P + 1):
            j = j0 + i
            qdd[k, i] = pin.aba(mt, dtr, q[j], v[j], u[j0] - Dj[j])
    Udot = np.zeros((K, P + 1, n))
    for k in range(K):
        js = slice(P * k, P * k + P + 1)
        Udot[k] = yddd[js] + (sig ** 2 + om ** 2) * ed[js] - 2 * sig * (ydd[js] - qdd[k])

    # ---- run-maximum stand-ins for the tube constants of A5 (G5: NOT sups over 𝒯), and the a-priori §2 chain
    # computed from them by the library (pinrobust.sampled_certificate): its conditions C1–C6 are asserted ----
    arg = ref._w[None, :] * t[:, None] + ref.phase[None, :]
    # the proof's ψ_k and c_k of the true state, with the spectral ‖L_k‖₂ (§11's I23ᵖ: the law's norm at q̃_k is ≥
    # ‖L_k‖₂/g_q for any norm ≥ the spectral one; the pairing I9d holds with any common norm value)
    nL2 = np.sqrt(evh[:, -1])
    psi_k = np.array([k0 * nL2[P * k] * np.linalg.norm(U[P * k]) + psiN[P * k] for k in range(K)])  # ψ_k at the samples
    # (noise) the stand-in for ℓ_ψv: ψ_N's change to the measured velocity per |L_kᵀn_k| (see the docstring)
    nx = np.linalg.norm(np.einsum("jab,ja->jb", Lc, noise), axis=1)  # |L_kᵀ n_k|
    lpv = float(np.max(np.abs(psiN_v - psiN)[nx > 0] / nx[nx > 0])) if eps_v else 0.0
    # (§11) ℓ_ψq's stand-in: ψ_N's change from q_k to the measured q̃_k (at the measured velocity) per |δ_k|
    nd = np.linalg.norm(delta, axis=1)
    lpq = float(np.max(np.abs(psiN_m - psiN_v)[nd > 0] / nd[nd > 0])) if eps_q else 0.0
    tube = TubeConstants(
        E_bar=max(np.linalg.norm(e, axis=1).max(), np.linalg.norm(e - delta, axis=1).max()),
        Ed_bar=max(np.linalg.norm(ed, axis=1).max(), np.linalg.norm(ed - noise, axis=1).max()),
        V_d=np.linalg.norm(ref.amplitude * ref._w * np.cos(arg), axis=1).max(),
        A=np.linalg.norm(ydd, axis=1).max(), J=np.linalg.norm(yddd, axis=1).max(),
        ell=max(nLt.max(), nLt_m.max()), m=Minv_d.max(0), ell_W=lW, ell_Nq=lNq_t.max(), ell_Nv=lNv_t.max(),
        psi_N_hat=max(psiN.max(), psiN_m.max()), psi_N_check=min(psiN.min(), psiN_m.min()),
        # the rate of ψ_N along the run stands in for ℓ_ψq V̄ + g ℓ_ψv Q̄_w + ℓ_ψt
        # (noise) ℓ_ψv's stand-in; with it Δψ̂ counts ψ_N's rate twice (ell_psi_t covers it): conservative
        ell_psi_t=(np.abs(np.diff(psiN)) / dt).max(), ell_psi_v=lpv, ell_psi_q=lpq, source="run maxima",
        # (§12) the whitened size of per-joint noise bounds uses √(sup M̂_ii): here the run's, true and measured points
        M_diag=np.maximum(np.einsum("jii->ji", Mh).max(0), np.einsum("jii->ji", Mh_m).max(0)))
    bounds = ((np.abs(noise).max(0), np.abs(delta).max(0)) if per_joint_noise else (eps_v, eps_q))
    cert = certify_sampled(tube, r0, sig, om, h, mass_bounds=(a_m, b_m), layer=layer, velocity_noise=bounds[0],
                           position_noise=bounds[1])
    tau_l = h + layer  # the robust term's divisor h + θ
    cv = cert.values
    m_i, Vbar = tube.m, tube.V_bar
    rho_bar, g, kap_hat, pm = cv["rho_bar"], cv["g"], cv["kappa_hat"], cv["p_minus"]
    Qw, Udw, lam_u = cv["Q_w"], cv["U_dot_w"], cv["lam_u"]
    eps_x, psi_n, dc, rho_q, g_q = cv["eps_x"], cv["psi_n"], cv["delta_c"], cv["rho_q"], cv["g_q"]
    dpsi_exact = cv["dpsi"] - (psi_n + pm * (dc + eps_x / (h + layer)))  # Δψ̂ of exact measurements
    m_crude = max(1.0, cv["p_plus"] - ez)

    wS, wT = _simpson_weights(P, dt), _trap_weights(P, dt)
    theta = dt * np.arange(P + 1)
    kern = np.exp(sig * (h - theta))  # e^{σ(h − θ)}
    per = []
    sdot_scale = 0.0
    for k in range(K):
        j0, j1 = P * k, P * k + P
        js = range(j0, j1 + 1)
        L0 = Lc[j0]
        Li = np.linalg.inv(L0)
        nL = nL2[j0]  # ‖L_k‖₂ (the proof's; the law's own norm is nLt, in c_m)
        xt = s[j0:j1 + 1] @ L0  # rows: L0ᵀ s(t)
        xi = e[j0:j1 + 1] @ L0
        nxt, nxi = np.linalg.norm(xt, axis=1), np.linalg.norm(xi, axis=1)
        X, xik = nxt[0], nxi[0]
        U0 = U[j0]
        psi0 = psi_k[k]
        c0 = psi0 / gam  # c_k of the true state
        # the law's own quantities, from the measured state (q_k + δ_k, q̇_k + n_k): s̃ = s − n + σδ,
        # Ũ = U − (σ² + ω²)δ + 2σn, its frame L̃_k = L(q̃_k) and norm ‖L̃_k‖
        nk, dk = noise[j0], delta[j0]
        s_m, U_m = s[j0] - nk + sig * dk, U0 - (sig ** 2 + om ** 2) * dk + 2 * sig * nk
        c_m = (k0 * nLt_m[j0] * np.linalg.norm(U_m) + psiN_m[j0]) / gam
        X_m = float(np.linalg.norm(Lc_m[j0].T @ s_m))
        alpha = 1 / tau_l if X_m <= c_m * tau_l else c_m / X_m
        sat = X_m > c_m * tau_l
        rep.saturated += int(sat)
        a = alpha * s_m
        # §0: the recorded torque is the law's formula (rounding of a few solves with M̂, cond ≲ 1e3)
        ulaw = Nh_m[j0] + Mh_m[j0] @ (U_m + a)
        rep.ident("§0 u_k = N̂ + M̂(U_k + a_k)", np.abs(ulaw - u[j0]).max(), 1e-9 * (1 + np.abs(u[j0]).max()), k)
        # frame quantities at every sub-step
        B = np.einsum("ab,jbc,dc->jad", Li, Mt[j0:j1 + 1], Li)
        R = np.einsum("ab,jbc,dc->jad", Li, Mh[j0:j1 + 1], Li)
        evB = np.linalg.eigvalsh(B)
        evR = np.linalg.eigvalsh(R)
        rho_j = np.abs(evR - 1).max(1)
        rho = rho_j.max()
        mum, mup = evB[:, 0].min(), evB[:, -1].max()
        # I2′: ‖Ṙ‖ ≤ λ_max(R)‖L⁻¹Ṁ̂L⁻ᵀ‖ and Grönwall, an equality when M̂ moves along one direction (the planar
        # arm). The integral is by the trapezoidal rule; its error, dt³|a''|/12 per sub-step (|a''| dt² from the
        # rate's second differences, the period's largest), is allowed for: ~1e-9 relative on the UR5, up to 4e-4
        # on the first sub-step of the planar arm (ρ ~ 5e-9 there, an excess of 2e-12 without it)
        rate = rateW[j0:j1 + 1]
        curv = np.abs(np.diff(rate, 2)).max() if P > 1 else 0.0
        cum = np.concatenate([[0.0], np.cumsum(0.5 * dt * (rate[:-1] + rate[1:]))])
        for i, j in enumerate(js):
            tau = i * dt
            quad = i * dt * curv / 12  # the trapezoidal error bound on cum[i]
            rep.ineq("I2a rho(t) <= exp(int |L^-1 M^' L^-T|) - 1", rho_j[i], math.expm1(cum[i]), k,
                     atol=ATOL + math.exp(cum[i]) * quad)
            rep.ineq("I2b ... <= exp(l_W Vbar tau) - 1", math.expm1(cum[i]), math.expm1(lW * Vbar * tau), k)
        rep.ineq("I2c rho_k <= rho_bar (C1)", rho, rho_bar, k)
        # I1
        rep.ineq("I1a (1-a)(1-rho_k) <= mu_k^-", (1 - a_m) * (1 - rho), mum, k)
        rep.ineq("I1b mu_k^+ <= (1+b)(1+rho_k)", mup, (1 + b_m) * (1 + rho), k)
        # I3 (with the Cholesky factor of M̂(q(t)) itself)
        for i, j in enumerate(js):
            rep.ineq("I3a |L_k^-1 L(t)| <= sqrt(1+rho_k)", _spec(Li @ Lc[j]), math.sqrt(1 + rho), k)
            rep.ineq("I3b |L(t)^-1 L_k| <= 1/sqrt(1-rho_k)", _spec(np.linalg.solve(Lc[j], L0)), 1 / math.sqrt(1 - rho), k)
        # I4
        x1, xi1 = Lc[j1].T @ s[j1], Lc[j1].T @ e[j1]
        rep.ineq("I4a |x_k+1| <= sqrt(1+rho_k)|xt(t_k+1)|", np.linalg.norm(x1), math.sqrt(1 + rho) * nxt[-1], k)
        rep.ineq("I4b |L_k+1^T e_k+1| <= sqrt(1+rho_k)|xi(t_k+1)|", np.linalg.norm(xi1), math.sqrt(1 + rho) * nxi[-1], k)
        # E1 (central differences of the recorded s against the plant's true q̈ under the recorded u_k);
        # tolerance: the truncation error of the central difference, ≤ |Δ²ṡ|/6 ≪ |Δ²ṡ| + 1e-6 max|ṡ|
        sdot_model = sig * s[j0:j1 + 1] - om ** 2 * e[j0:j1 + 1] + U[j0:j1 + 1] - qdd[k]
        sdot_scale = max(sdot_scale, np.abs(sdot_model).max())
        fd = (s[j0 + 2:j1 + 1] - s[j0:j1 - 1]) / (2 * dt)
        d2 = np.abs(sdot_model[2:] - 2 * sdot_model[1:-1] + sdot_model[:-2])
        resid = np.abs(fd - sdot_model[1:-1])
        tolE1 = d2 + 1e-6 * max(1.0, sdot_scale)
        rep.ident("E1 s' = sigma s - w^2 e - a_k + eps", (resid / tolE1).max(), 1.0, k)
        # E2: r from the true q̈ against r_U + r_M + r_N + r_V (rounding of solves with B, cond ≲ 10)
        rU = (U[j0:j1 + 1] - U0) @ L0
        rM = (L0.T @ U0)[None, :] - np.linalg.solve(B, np.broadcast_to(L0.T @ U0, (P + 1, n))[..., None])[..., 0]
        rN = np.linalg.solve(B, (dN[j0:j1 + 1] @ Li.T)[..., None])[..., 0]
        rV = np.linalg.solve(B, ((Nh[j0:j1 + 1] - Nh[j0]) @ Li.T)[..., None])[..., 0]
        x0 = xt[0]
        r_def = (U[j0:j1 + 1] - qdd[k]) @ L0 + alpha * np.linalg.solve(B, np.broadcast_to(x0, (P + 1, n))[..., None])[..., 0]
        r = rU + rM + rN + rV
        # (E2 with noise, §11) r_n = B⁻¹[α̃L_kᵀ(n − σδ) + L_kᵀ((σ² + ω²)δ − 2σn) − (R̃ − I)L_kᵀ(Ũ + ã)
        # + L_k⁻¹(N̂_k − N̂(q̃_k, ṽ_k))], constant but for B(t); R̃ = L_k⁻¹M̂(q̃_k)L_k⁻ᵀ (I without position noise)
        Rt = Li @ Mh_m[j0] @ Li.T
        rn_in = (alpha * (L0.T @ (nk - sig * dk)) + L0.T @ ((sig ** 2 + om ** 2) * dk - 2 * sig * nk)
                 - (Rt - np.eye(n)) @ (L0.T @ (U_m + a)) + Li @ (Nh[j0] - Nh_m[j0]))
        rn = np.linalg.solve(B, np.broadcast_to(rn_in, (P + 1, n))[..., None])[..., 0]
        r_exact = r  # the forcing of exact measurements (I5–I9 bound it)
        r = r + rn
        scale = 1 + np.abs((U[j0:j1 + 1] - qdd[k]) @ L0).max() + alpha * np.linalg.norm(x0)
        rep.ident("E2 r(true qdd) = r_U + r_M + r_N + r_V (+ r_n)", np.abs(r_def - r).max(), 1e-9 * scale, k)
        # E2, the x̃ equation: d/dt x̃ = σx̃ − ω²ξ − α B⁻¹ x_k + r (central differences, as E1)
        xdot = sig * xt - om ** 2 * xi - alpha * np.linalg.solve(B, np.broadcast_to(x0, (P + 1, n))[..., None])[..., 0] + r
        fdx = (xt[2:] - xt[:-2]) / (2 * dt)
        d2x = np.abs(xdot[2:] - 2 * xdot[1:-1] + xdot[:-2])
        rep.ident("E2 xt' = sigma xt - w^2 xi - alpha B^-1 x_k + r",
                  (np.abs(fdx - xdot[1:-1]) / (d2x + 1e-6 * max(1.0, np.abs(xdot).max()))).max(), 1.0, k)
        nr = np.linalg.norm(r, axis=1)
        rbar = nr.max()  # the whole forcing, r + r_n, which E3 and Lemma 5 see
        rbar_x = np.linalg.norm(r_exact, axis=1).max()  # the part of exact measurements, which (I9) bounds
        if noisy:  # §10–§11: the noise's own steps
            nrn = np.linalg.norm(rn, axis=1).max()
            rep.ineq("I22a |L_k^T (n_k - sigma delta_k)| <= eps_x", np.linalg.norm(L0.T @ (nk - sig * dk)), eps_x, k)
            rep.ineq("I22 |r_n| <= psi_n", nrn, psi_n, k)
            rep.ineq("I23 c_k - c~_k/g_q <= delta_c", c0 - c_m / g_q, dc, k)
            rep.ineq("I22b |x~_k| <= g_q(|x_k| + eps_x)", X_m, g_q * (X + eps_x), k)
        if eps_q:  # (I26): the measured frame against the true one
            evRt = np.linalg.eigvalsh(_sym(Rt))
            rep.ineq("I26a |R~_k - I| <= rho_q", np.abs(evRt - 1).max(), rho_q, k)
            # (as an excess over 1: its ratio to 1 + ρ_q ≈ 1 would say nothing; the frame factors ‖L_k⁻¹L̃_k‖ and
            # ‖L̃_k⁻¹L_k‖ are √‖R̃_k‖ and √‖R̃_k⁻¹‖ exactly, so g_q bounds them by this check)
            rep.ineq("I26b max(|R~_k|, |R~_k^-1|) - 1 <= rho_q", max(evRt[-1], 1 / evRt[0]) - 1, rho_q, k)
        xibar = nxi.max()
        # I5′–I8′ (local form: actual inter-sample differences; then the a-priori form with run constants)
        pkp_ = 1 / mum  # p_k⁺ ≥ ‖B⁻¹‖
        dNw = np.linalg.norm((Nh[j0:j1 + 1] - Nh[j0]) @ Li.T, axis=1)  # |L_k⁻¹(N̂(t) − N̂_k)|
        kap = max(1 / mum - 1, 1 - 1 / mup)
        rUn, rVn = np.linalg.norm(rU, axis=1), np.linalg.norm(rV, axis=1)
        qddw = np.linalg.norm(qdd[k] @ L0, axis=1)  # |L_kᵀ q̈|
        Udotw = np.linalg.norm(Udot[k] @ L0, axis=1)  # |L_kᵀ U̇|
        for i in range(P + 1):
            tau = i * dt
            rep.ineq("I5 |r_U| <= U'_w tau", rUn[i], Udw * tau, k)
            rep.ineq("I6a |r_M| <= kappa_k |L_k||U_k|", np.linalg.norm(rM[i]), kap * nL * np.linalg.norm(U0), k)
            rep.ineq("I7 |r_N| <= zeta psi_N(t)/sqrt(1-rho_k)", np.linalg.norm(rN[i]),
                     zeta * psiN[j0 + i] / math.sqrt(1 - rho), k)
            rep.ineq("I8a |r_V| <= p_k^+ |L_k^-1(N^(t)-N^_k)|", rVn[i], pkp_ * dNw[i], k)
            rep.ineq("I8b |L_k^-1(N^(t)-N^_k)| <= (g l_Nq V + (1+rho) l_Nv Q_w) tau", dNw[i],
                     (g * tube.ell_Nq * Vbar + (1 + rho_bar) * tube.ell_Nv * Qw) * tau, k)
            rep.ineq("I9b |L_k^T qdd| <= Q_w", qddw[i], Qw, k)
            rep.ineq("I9b |L_k^T U'| <= U'_w", Udotw[i], Udw, k)
        rep.ineq("I6b kappa_k <= kappa_hat", kap, kap_hat, k)
        nu_k = rUn.max() + pkp_ * dNw.max()
        psi_plus = kap * nL * np.linalg.norm(U0) + zeta * psiN[j0:j1 + 1].max() / math.sqrt(1 - rho) + nu_k
        rep.ineq("I9a rbar_k <= psi+_k", rbar_x, psi_plus, k)
        # the same with the a-priori κ̂ = max(p⁺ − 1, 1 − p⁻) in place of the measured κ_k: what a
        # certificate can use (G7); its max over the run is the ψ̂⁺ of the comparison below (as in §8)
        # the model-error part in the frozen frame: L_kᵀU_k = L_kᵀÿd + (ω² − σ²)ξ_k − 2σ x_k
        LU = np.linalg.norm(L0.T @ U0)
        rep.ineq("I9e |L_k^T U_k| <= l A + |w^2-s^2||xi_k| + 2|s||x_k|", LU,
                 nL * np.linalg.norm(ydd[j0]) + abs(om ** 2 - sig ** 2) * xik + 2 * abs(sig) * X, k)
        rep.ineq("I9c rbar_k <= psi0+ + 2|s|kappa_hat|x_k| + |w^2-s^2|kappa_hat|xi_k|", rbar_x,
                 cv["psi0_plus"] - psi_n + 2 * abs(sig) * kap_hat * X + cv["a_xi"] * xik, k)
        if sat:  # the saturated pairing: ψ⁺_k − p⁻c_k ≤ Δψ̂ − m̄′ψ_N,k (the U-parts cancel: C3b)
            rep.ineq("I9d psi+_k - p^- c_k <= dpsi - m' psi_N,k", psi_plus - pm * c0 + cv["m_prime"] * psiN[j0],
                     dpsi_exact, k)
            if noisy:  # (I24): the same with the noise: ψ⁺_k + ψ_n − p⁻(c̃_k/g_q − λε_x/h) against the noise's Δψ̂
                rep.ineq("I24 psi+_k + psi_n - p^-(c~_k/g_q - eps_x/(h+theta)) <= dpsi - m' psi_N,k",
                         psi_plus + psi_n - pm * (c_m / g_q - eps_x / tau_l) + cv["m_prime"] * psiN[j0], cv["dpsi"], k)
        # E3 at τ = h: Simpson over the sub-steps; tolerance 2|Simpson − trapezoid| + rounding
        Binv = np.linalg.inv(B)
        Pk_S = np.einsum("j,jab->ab", wS * kern, Binv) / (h * beta)
        Pk_T = np.einsum("j,jab->ab", wT * kern, Binv) / (h * beta)
        forc = -om ** 2 * xi + r
        fS = (wS * kern) @ forc
        fT = (wT * kern) @ forc
        pred = (ez * np.eye(n) - alpha * h * beta * Pk_S) @ x0 + fS
        predT = (ez * np.eye(n) - alpha * h * beta * Pk_T) @ x0 + fT
        rep.ident("E3 xt(t_k+1) = (e^-z - alpha h beta P_k) x_k + f_k",
                  np.linalg.norm(pred - xt[-1]), 2 * np.linalg.norm(pred - predT) + 1e-10 * (1 + X), k)
        evP = np.linalg.eigvalsh(_sym(Pk_S))
        rep.ineq("E3' spec P_k(h) within [1/mu+, 1/mu-]", max(evP[-1] * mum, (1 / mup) / evP[0]), 1.0, k, slack=1e-6)
        # I10
        rep.ineq("I10 |f_k(h)| <= h beta (w^2 xibar + rbar)", np.linalg.norm(fS), h * beta * (om ** 2 * xibar + rbar), k)
        # I11♯ / I11
        pkm, pkp = 1 / mup, 1 / mum
        Ysup = nxt.max()
        Y = alpha * h * X  # α_k X h = min(λX, c_k h) (noise: c̃_k h X/|x̃_k| when saturated)
        if sat and noisy:  # (I25): Y′ ≥ c̃_k h/g_q − λε_x
            rep.ineq("I25 c~_k h/g_q - lam eps_x <= alpha h X", c_m * h / g_q - h / tau_l * eps_x, Y, k)
        Gam = max(abs(ez * X - beta * Y * pkm), abs(ez * X - beta * Y * pkp))
        F = h * beta * (om ** 2 * xibar + rbar)
        rep.ineq("I11# |xt(t_k+1)| <= Gamma_k + h beta F", nxt[-1], Gam + F, k)
        per.append(dict(X=X, xik=xik, x1=np.linalg.norm(x1), xi1=np.linalg.norm(xi1), Ysup=Ysup, Gam=Gam, c0=c0,
                        c_m=c_m, sat=sat, rho=rho, F=F, xt1=nxt[-1]))
        # I12♯ (τ > 0 only: at τ = 0 it is trivially an equality, review finding 9), I12, I13
        for i in range(1, P + 1):
            tau = i * dt
            rep.ineq("I12# |xt(t)| <= max(|x_k|, Gamma_k + h beta F)", nxt[i], max(X, Gam + F), k)
            rep.ineq("I12 |xt(t)| <= m|x_k| + tau(w^2 xibar + rbar)", nxt[i], m_crude * X + tau * (om ** 2 * xibar + rbar), k)
            rep.ineq("I13a |xi(t)| <= e^-|s|tau|xi_k| + phi(tau) sup|xt|", nxi[i],
                     math.exp(-abs(sig) * tau) * xik + phi(tau) * nxt[:i + 1].max(), k)
        rep.ineq("I13b xibar <= |xi_k| + h beta sup|xt|", xibar, xik + h * beta * Ysup, k)
        rep.ineq("I14# sup|xt| <= max(|x_k|, (Gamma + h beta(w^2|xi_k| + rbar))/(1-q2))", Ysup,
                 max(X, (Gam + h * beta * (om ** 2 * xik + rbar)) / (1 - q2)), k)
        rep.ineq("I14 xibar <= (|xi_k| + h m|x_k| + h^2 rbar)/(1-h^2 w^2)", xibar,
                 (xik + h * m_crude * X + h * h * rbar) / (1 - h * h * om ** 2), k)
        # I15, I16 (per joint; I16 with |s_i| by its sup over [t_k, t], the form Theorem 1 uses)
        sq0 = np.sqrt(Minv_d[j0])
        for i in range(P + 1):
            sj = s[j0 + i]
            rep.ineq("I15a |s_i| <= sqrt((M^_k^-1)_ii)|xt|", (np.abs(sj) / sq0).max(), nxt[i], k)
            rep.ineq("I15b sqrt((M^_k^-1)_ii) <= sqrt(m_i)", (sq0 / np.sqrt(m_i)).max(), 1.0, k)
            if i:
                tau = i * dt
                sup_s = np.abs(s[j0:j0 + i + 1]).max(0)
                rhs16 = math.exp(-abs(sig) * tau) * np.abs(e[j0]) + phi(tau) * sup_s
                lhs16 = np.abs(e[j0 + i])
                ii = int(np.argmax(lhs16 - rhs16))
                rep.ineq("I16 |e_i(t)| <= e^-|s|tau|e_i(t_k)| + phi(tau) sup|s_i|", lhs16[ii], rhs16[ii], k)
    # ---- the a-priori comparison (§5) along the run: Lemma 5's closed forms (I11), one step of T (I17),
    # the trajectory from the initial state (I18, I19), the box and C1–C6 (I20, I21) ----
    A_ = {key: np.array([p_[key] for p_ in per]) for key in per[0]}
    for k, p_ in enumerate(per):
        X, Gam, c0 = p_["X"], p_["Gam"], p_["c0"]
        if not p_["sat"]:
            rep.ineq("I11 unsat: Gamma_k <= lam_u X", Gam, lam_u * X, k)
        else:  # (noise: c̃_k h/g_q − λε_x in place of c_k h)
            rep.ineq("I11 sat: Gamma_k <= max(lam_u X, e^-z X - beta p^- c_k h)", Gam,
                     max(lam_u * X, ez * X - beta * pm * (p_["c_m"] * h / g_q - h / tau_l * eps_x)), k)
        Tx, Txi = cert.T(X, p_["xik"])
        rep.ineq("I17a |x_k+1| <= T_1(|x_k|, |xi_k|)", p_["x1"], Tx, k)
        rep.ineq("I17b |L_k+1^T e_k+1| <= T_2(|x_k|, |xi_k|)", p_["xi1"], Txi, k)
        rep.ineq("I17c sup|xt| <= Y(|x_k|, |xi_k|)", p_["Ysup"], cert.Y(X, p_["xik"]), k)
    _box_checks(rep, cert, A_["X"], A_["xik"], t, e, ed, P, K, sig)
    rep.certificate = cert
    return rep
