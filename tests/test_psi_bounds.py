"""pinrobust.uncertainty.psi_bounds: the compiled ψ̄_N bounds (ScalingPsiBound, SetPsiBound) against numpy.

Tolerances: the compiled sweep and Pinocchio compute the same sums in other orders (world-frame
spatial vectors against local frames): 1e-12 relative to the largest entry is ~5e3 ulps of margin
(the worst seen is 6e-15). Maxima are compared at 1e-12 relative (a Gray code against a direct
evaluation). Plants rebuilt with ``scaled_model`` carry rounding of ``N`` itself, ~1e-15 of |N|
while ΔN is ~0.1 |N|: 1e-10 relative.
"""

from __future__ import annotations

import itertools

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr
from pinrobust.exceptions import InvalidParameterError, MassMatrixError
from pinrobust.uncertainty.psi_bounds import ScalingPsiBound
from pinrobust.uncertainty.true_plant import scaled_model

from conftest import assert_close


@pytest.fixture(scope="module")
def baxter() -> pr.Robot:
    """A branched robot: three subtrees of the base (head, two arms with grippers), 19 joints."""
    return pr.load_robot("baxter")


def _whitened(bound: ScalingPsiBound, robot, q, v) -> np.ndarray:
    """Columns ``L⁻¹N_k`` (M̂ = LLᵀ) from Pinocchio's CRBA and regressor, in numpy."""
    M = pin.crba(robot.model, robot.create_data(), q)
    return np.linalg.solve(np.linalg.cholesky(M), bound.per_part_bias(q, v))


def _vertex_max(bound: ScalingPsiBound, W: np.ndarray, parts=None) -> float:
    """``max |Wδ|`` over every vertex of the box (numpy brute force)."""
    lo, hi = bound._box
    parts = range(W.shape[1]) if parts is None else parts
    V = np.array(list(itertools.product(*[(lo[k], hi[k]) for k in parts])))
    return float(np.sqrt(np.max(np.sum((V @ W[:, list(parts)].T) ** 2, axis=1))))


def test_regressor_identity(robots, rng):
    # RNEA is linear in the inertial parameters: rnea(q, v, a) = Y(q, v, a) π
    for robot in robots.values():
        model, data = robot.model, robot.create_data()
        pi = np.concatenate([model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)])
        for _ in range(20):
            q = pin.randomConfiguration(model)
            v, a = rng.normal(size=robot.nv), rng.normal(size=robot.nv)
            Y = pin.computeJointTorqueRegressor(model, data, q, v, a)
            tau = pin.rnea(model, data, q, v, a)
            # armature (rotor inertia) is not an inertial parameter of the bodies
            np.testing.assert_allclose(Y @ pi + model.armature * a, tau, rtol=1e-10, atol=1e-10)


def test_compiled_sweep_equals_pinocchio(robots, baxter, rng):
    """The sweep's M̂ is Pinocchio's CRBA and its per-part N_k the regressor's Y_k π_k; Σ_k N_k = RNEA."""
    for robot in [*robots.values(), baxter, pr.add_payload(robots["ur5"], "tool0", mass=1.5, offset=(0, 0.02, 0.05))]:
        bound = ScalingPsiBound(robot, (0.8, 1.2), (0.5, 1.5), inertia_scale=(0.9, 1.1))
        assert bound._compiled, robot.name
        data = robot.create_data()
        for _ in range(10):
            q, v = pin.randomConfiguration(robot.model), rng.normal(0, 2, robot.nv)
            M, N = bound.compiled_bias(q, v)
            Mr, Nr = pin.crba(robot.model, data, q), bound.per_part_bias(q, v)
            assert_close(M, Mr, 0.0, 1e-12 * np.abs(Mr).max(), f"{robot.name} M̂")
            assert_close(N, Nr, 0.0, 1e-12 * np.abs(Nr).max(), f"{robot.name} N_k")
            rnea = pin.rnea(robot.model, data, q, v, np.zeros(robot.nv))
            assert_close(N.sum(axis=1), rnea, 0.0, 1e-12 * np.abs(rnea).max(), f"{robot.name} Σ N_k")


def test_exact_bound_is_the_vertex_maximum(robots, rng):
    """Up to exact_parts parts per subtree, ψ̄_N = max over all vertices of |L⁻¹ Σ_k δ_k N_k|."""
    cases = [(robots["ur5"], {}), (robots["panda"], {}), (robots["talos_arm"], {}),
             (robots["planar_2link"], {}),
             (robots["ur5"], dict(inertia_scale=(0.7, 1.1), exact_parts=12)),  # 12 parts, asymmetric box
             (pr.add_payload(robots["panda"], "panda_hand", mass=1.0), dict(payload_scale=(0.0, 2.0)))]
    for robot, kw in cases:
        bound = ScalingPsiBound(robot, (0.8, 1.2), **kw)
        assert bound.exact
        for _ in range(10):
            q, v = pin.randomConfiguration(robot.model), rng.normal(0, 2, robot.nv)
            assert bound(q, v) == pytest.approx(_vertex_max(bound, _whitened(bound, robot, q, v)), rel=1e-12)


def test_branched_robot_is_exact_per_subtree(baxter, rng):
    """Baxter's 19 parts sit in subtrees of 1, 9 and 9: orthogonal, so the maximum is exact
    (the brute force takes all 2^19 vertices)."""
    bound = ScalingPsiBound(baxter, (0.8, 1.2))
    assert bound.exact and len(bound.parts) == 19 and len(bound._blocks) == 3
    for _ in range(3):
        q, v = pin.randomConfiguration(baxter.model), rng.normal(0, 2, baxter.nv)
        W = _whitened(bound, baxter, q, v)
        assert bound(q, v) == pytest.approx(_vertex_max(bound, W), rel=1e-12)


def test_chunked_bound_is_valid_and_no_looser_than_centre_plus_radius(robots, rng):
    """With fewer exact_parts than parts, ψ̄_N is an upper bound of the maximum, and at most
    |W m| + Σ r_k |w_k| (what the library gave before)."""
    robot = robots["panda"]
    for scale in ((0.8, 1.2), (0.6, 1.3)):
        exact = ScalingPsiBound(robot, scale)
        for parts in (1, 2, 3, 5):
            bound = ScalingPsiBound(robot, scale, exact_parts=parts)
            assert not bound.exact
            for _ in range(10):
                q, v = pin.randomConfiguration(robot.model), rng.normal(0, 2, robot.nv)
                W = _whitened(bound, robot, q, v)
                lo, hi = bound._box
                centre_radius = np.linalg.norm(W @ (0.5 * (lo + hi))) + np.sum(0.5 * (hi - lo) * np.linalg.norm(W, axis=0))
                value, maximum = bound(q, v), exact(q, v)
                assert maximum == pytest.approx(_vertex_max(bound, W), rel=1e-12)
                assert value >= maximum * (1 - 1e-12)
                assert value <= centre_radius * (1 + 1e-12)


def test_bound_covers_actual_scaled_plants(robots, rng):
    """Brute force on rebuilt plants (separate mass and inertia factors): |L⁻¹(N_true − N̂)| ≤ ψ̄_N at
    vertices and random points of the box; on the 2-link arm every vertex, and the maximum is reached."""
    lo, hi, ilo, ihi = 0.7, 1.2, 0.9, 1.3
    for name in ("planar_2link", "ur5"):
        robot = robots[name]
        bound = ScalingPsiBound(robot, (lo, hi), inertia_scale=(ilo, ihi), exact_parts=12)
        model, data, n = robot.model, robot.create_data(), robot.nv
        vertices = [(np.array(c[:n]), np.array(c[n:])) for c in itertools.product(*[(lo, hi)] * n, *[(ilo, ihi)] * n)]
        every = len(vertices) <= 64
        if not every:
            vertices = [vertices[k] for k in rng.choice(len(vertices), 64, replace=False)]
        points = vertices + [(rng.uniform(lo, hi, n), rng.uniform(ilo, ihi, n)) for _ in range(30)]
        plants = [scaled_model(robot, m, i, np.zeros(0)).model for m, i in points]
        datas = [p.createData() for p in plants]
        for _ in range(4):
            q, v = pin.randomConfiguration(model), rng.normal(0, 2, n)
            L = np.linalg.cholesky(pin.crba(model, data, q))
            nominal = pin.rnea(model, data, q, v, np.zeros(n))
            values = [np.linalg.norm(np.linalg.solve(L, pin.rnea(p, d, q, v, np.zeros(n)) - nominal))
                      for p, d in zip(plants, datas)]
            psi = bound(q, v)
            assert max(values) <= psi * (1 + 1e-10), name
            if every:
                assert max(values) == pytest.approx(psi, rel=1e-10)


def test_regressor_fallback_gives_the_same_bound(robots, rng):
    """Robots with joints the sweep does not model use CRBA and the regressor: the same value."""
    robot = robots["panda"]
    compiled, fallback = ScalingPsiBound(robot, (0.8, 1.2)), ScalingPsiBound(robot, (0.8, 1.2))
    fallback._compiled = False
    for _ in range(10):
        q, v = pin.randomConfiguration(robot.model), rng.normal(0, 2, robot.nv)
        assert fallback(q, v) == pytest.approx(compiled(q, v), rel=1e-12)
        with pytest.raises(InvalidParameterError, match="does not model"):
            fallback.compiled_bias(q, v)


def test_continuous_joints_are_swept(rng):
    """A continuous joint (q = (cos θ, sin θ)) is modelled as Pinocchio does."""
    model = pin.Model()
    j1 = model.addJoint(0, pin.JointModelRUBZ(), pin.SE3.Identity(), "j1")
    model.appendBodyToJoint(j1, pin.Inertia(1.0, np.array([0.3, 0.0, 0.0]), np.diag([0.01, 0.02, 0.02])), pin.SE3.Identity())
    j2 = model.addJoint(j1, pin.JointModelRevoluteUnaligned(0.0, 0.6, 0.8),
                        pin.SE3(np.eye(3), np.array([0.5, 0.0, 0.0])), "j2")
    model.appendBodyToJoint(j2, pin.Inertia(0.7, np.array([0.2, 0.05, 0.0]), np.diag([0.01, 0.015, 0.02])), pin.SE3.Identity())
    j3 = model.addJoint(j2, pin.JointModelPrismaticUnaligned(0.6, 0.0, 0.8), pin.SE3.Identity(), "j3")
    model.appendBodyToJoint(j3, pin.Inertia(0.4, np.array([0.0, 0.05, 0.1]), np.diag([0.01, 0.01, 0.01])), pin.SE3.Identity())
    bound = ScalingPsiBound(pr.Robot.from_pinocchio(model, name="mixed"), (0.8, 1.2))
    assert bound._compiled
    data = model.createData()
    for _ in range(10):
        q, v = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq)), rng.normal(0, 2, model.nv)
        M, N = bound.compiled_bias(q, v)
        assert_close(M, pin.crba(model, data, q), 0.0, 1e-12, "M̂")
        assert_close(N, bound.per_part_bias(q, v), 0.0, 1e-12 * np.abs(N).max(), "N_k")


def test_arguments_and_failures(robots):
    robot = robots["ur5"]
    for bad in (0, 21, 2.5, True):
        with pytest.raises(InvalidParameterError, match="exact_parts must be an integer in"):
            ScalingPsiBound(robot, (0.8, 1.2), exact_parts=bad)
    bound = ScalingPsiBound(robot, (0.8, 1.2))
    with pytest.raises(MassMatrixError):
        bound.at_mass_matrix(robot.q0, np.zeros(robot.nv), -np.eye(robot.nv))


def test_compiled_friction_term_equals_its_numpy_definition(robots, rng):
    """The friction/disturbance part of ψ̄_N, ‖L⁻¹‖(|F_v|q̇| + F_c| + d) with ‖L⁻¹‖ = 1/√λ_min(M̂),
    against eigvalsh (both double precision: 1e-12 relative is ~1e3 ulps of margin)."""
    for name in ("ur5", "panda", "planar_2link"):
        robot = robots[name]
        uset = pr.UncertaintySet(robot, mass=(0.9, 1.1), viscous=(0.0, 0.5), coulomb=(0.0, 1.0), disturbance=2.0)
        bound = uset.bounds().psi_n_bar
        data = robot.create_data()
        for _ in range(50):
            q, v = pin.randomConfiguration(robot.model), rng.normal(0, 2, robot.nv)
            lam_min = np.linalg.eigvalsh(pin.crba(robot.model, data, q))[0]
            expected = (np.linalg.norm(0.5 * np.abs(v) + 1.0) + 2.0) / np.sqrt(lam_min)
            assert bound(q, v) - bound.inertial(q, v) == pytest.approx(expected, rel=1e-12)


def test_bounds_survive_a_pickle(robots, rng):
    """Campaign workers get pickled bounds: the copy gives the same values, and SetPsiBound's
    friction term still reads the M̂ its own sweep wrote."""
    import pickle

    robot = robots["ur5"]
    for bound in (ScalingPsiBound(robot, (0.8, 1.2)),
                  pr.UncertaintySet(robot, mass=(0.9, 1.1), viscous=(0.0, 0.5), disturbance=1.0).bounds().psi_n_bar):
        copy = pickle.loads(pickle.dumps(bound))
        for _ in range(5):
            q, v = pin.randomConfiguration(robot.model), rng.normal(0, 2, robot.nv)
            assert copy(q, v) == bound(q, v)


def test_inputs_are_checked_or_copied(robots, rng):
    """Wrong sizes raise ShapeError (the compiled sweep never reads past q or v); lists, read-only
    and strided arrays are copied and give the same value."""
    from pinrobust.exceptions import ShapeError

    robot = robots["ur5"]
    bound = ScalingPsiBound(robot, (0.8, 1.2))
    q, v = pin.randomConfiguration(robot.model), rng.normal(0, 2, robot.nv)
    with pytest.raises(ShapeError, match=r"q has shape \(5,\), expected \(6,\)"):
        bound(q[:5], v)
    with pytest.raises(ShapeError, match=r"v has shape \(7,\), expected \(6,\)"):
        bound(q, np.zeros(7))
    value = bound(q, v)
    frozen = q.copy()
    frozen.setflags(write=False)
    assert bound(list(q), list(v)) == value
    assert bound(frozen, v) == value
    assert bound(np.repeat(q, 2)[::2], v) == value
