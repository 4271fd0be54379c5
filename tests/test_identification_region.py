"""``r0`` proven over a tube around the reference (docs/identification.md, Proposition 4): every inequality of
the proof evaluated at random points of its cells, and the result against an independent oracle (the mass
matrix of plants on the ellipsoid's boundary, from Pinocchio's CRBA on a model carrying their parameters)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr
from pinrobust.exceptions import IdentificationError, InvalidParameterError
from pinrobust.identification import BaseParameters, ConfigurationTube, ParameterSet, prove_r0_over
from pinrobust.identification.region import TubeProver, _inverse_factor, _MassForms
from tube_points import tube_configurations

#: Relative slack on inequalities evaluated in double precision (the bounds are sums of ~10⁴ terms).
RTOL = 1e-9


@pytest.fixture(scope="module")
def base(ur5):
    return BaseParameters.for_robot(ur5)


@pytest.fixture(scope="module")
def pset(ur5, base):
    """A synthetic confidence set about the URDF's own parameters: the centre 0.5 % off, standard deviations
    0.3 % of each base parameter (plus a floor), as an identification from a good log gives."""
    rng = np.random.default_rng(5)
    pi = base.layout.of(ur5)
    beta = base.K @ pi
    sd = 3e-3 * (np.abs(beta) + 1e-2)
    A = rng.normal(size=(beta.size, beta.size)) * 0.1 + np.eye(beta.size)  # correlated, positive definite
    cov = (A * sd[:, None]) @ (A * sd[:, None]).T
    centre = beta + 5e-3 * np.abs(beta) * rng.choice((-1.0, 1.0), beta.size)
    return ParameterSet(base, centre, cov, 0.95, pi)


@pytest.fixture(scope="module")
def tube(ur5):
    ref = pr.Sinusoid(center=ur5.q0, amplitude=0.2, frequency=0.3)
    return ConfigurationTube(ref, 0.5, width=0.03)


@pytest.fixture(scope="module")
def proof(pset, ur5, tube):
    return prove_r0_over(pset, ur5, tube)


def _plant_model(ur5, base, pset, delta_beta):
    """A Pinocchio model whose base parameters are the controller's plus ``delta_beta`` (lifted by the
    pseudo-inverse of K; any lift gives the same M by Lemma 1)."""
    pi = base.layout.of(ur5) + np.linalg.pinv(base.K) @ delta_beta
    model = ur5.model.copy()
    for k in range(base.layout.bodies):
        model.inertias[k + 1] = pin.Inertia.FromDynamicParameters(pi[base.layout.body(k)])
    return model


def _boundary_directions(pset, rng, count):
    """Unit vectors ``u``: the ellipsoid's boundary is ``c + χ S u``."""
    u = rng.normal(size=(count, pset.dimension))
    return u / np.linalg.norm(u, axis=1, keepdims=True)


def _whitened_error(ur5, model, q):
    data, data_hat = model.createData(), ur5.model.createData()
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    Mh = pin.crba(ur5.model, data_hat, q)
    Mh = np.triu(Mh) + np.triu(Mh, 1).T
    Li = np.linalg.inv(np.linalg.cholesky(Mh))
    return float(np.linalg.norm(Li @ (M - Mh) @ Li.T, 2))


def test_the_proof_bounds_boundary_plants_everywhere_in_the_tube(ur5, base, pset, tube, proof):
    """At 30 configurations of the tube (corners included), plants on the ellipsoid's boundary — random
    directions and the one Proposition 2 is attained along — have ``‖L⁻¹ΔML⁻ᵀ‖ ≤ r0`` (oracle: CRBA of a
    model carrying their parameters), and Proposition 2 itself stays below ``r0``. The proof costs little:
    ``r0`` is within 25 % of the largest sampled Proposition 2 value (the split tolerance)."""
    rng = np.random.default_rng(11)
    c, S, chi = pset.offset, pset._sqrt, pset.radius
    prover = TubeProver(pset, ur5, ur5.q0)
    rows = prover.forms.rows
    worst_plant, worst_prop2 = 0.0, 0.0
    for q in tube_configurations(ur5, tube, rng, 30):
        prop2 = pset.r0_at(ur5, q)
        assert prop2 <= proof.r0 * (1 + RTOL), f"Proposition 2 at q = {q} is {prop2:.6g} > proven r0 {proof.r0:.6g}"
        worst_prop2 = max(worst_prop2, prop2)
        W = prover.whitening(q)
        GS = np.einsum("ab,bip,ji->ajp", W, prover.forms.delta(q), W).reshape(ur5.nv**2, -1) @ S[rows]
        attaining = np.linalg.svd(GS)[2][0]  # the direction of the ellipsoid's largest whitened ΔM
        for u in [attaining, -attaining, *_boundary_directions(pset, rng, 3)]:
            r = _whitened_error(ur5, _plant_model(ur5, base, pset, c + chi * S @ u), q)
            assert r <= proof.r0 * (1 + RTOL)
            worst_plant = max(worst_plant, r)
    assert proof.largest_centre <= proof.r0
    assert proof.r0 <= 1.25 * max(worst_prop2, proof.largest_centre) * (1 + RTOL)
    assert worst_plant > 0.5 * proof.r0, "the attaining plants should use a sizeable part of the bound"


def test_every_inequality_of_a_cell_holds_at_random_points(ur5, base, pset, tube):
    """For cells of half-width 0.05 rad about tube configurations, at random offsets δ in the box and for
    plants on the ellipsoid's boundary: the exact first and second derivatives against central differences;
    the Taylor remainders of ΔM below ½ κ η² K_Δ and of M̂ below the Hessian term plus κ η³ K_M / 6;
    ``‖R − I‖ ≤ rho``; ``‖W ΔM Wᵀ‖ ≤ first + remainder``; and the cell's bound above ``‖L(q)⁻¹ΔM(q)L(q)⁻ᵀ‖``."""
    rng = np.random.default_rng(3)
    prover = TubeProver(pset, ur5, ur5.q0)
    dep = prover.dependent
    c, S, chi = pset.offset, pset._sqrt, pset.radius
    rows = prover.forms.rows
    eta = 0.05
    for centre in tube_configurations(ur5, tube, rng, 3):
        cell = prover.cell(centre, eta)
        assert cell.at_centre <= cell.first * (1 + RTOL)
        W = prover.whitening(centre)
        dA, dM = prover.derivatives(centre)
        H = prover.hessian(centre)
        # the five-angle rules are exact: central differences agree to O(h²) (h = 1e-5 for the first derivative,
        # 1e-4 for the second, where rounding ~ ε‖M‖/h² is 1e-8 of the entries)
        for j, idx in enumerate(dep):
            h = 1e-5
            qp, qm = centre.copy(), centre.copy()
            qp[idx] += h
            qm[idx] -= h
            fd = (prover.forms.nominal(qp) - prover.forms.nominal(qm)) / (2 * h)
            np.testing.assert_allclose(dM[j], fd, atol=1e-7 * np.abs(fd).max() + 1e-9)
            for l, jdx in enumerate(dep):
                h = 1e-4
                e_j, e_l = np.zeros_like(centre), np.zeros_like(centre)
                e_j[idx], e_l[jdx] = h, h
                f = prover.forms.nominal
                fd2 = (f(centre + e_j + e_l) - f(centre + e_j - e_l) - f(centre - e_j + e_l)
                       + f(centre - e_j - e_l)) / (4 * h * h)
                np.testing.assert_allclose(H[j, l], fd2, atol=1e-5 * np.abs(H).max())
        for _ in range(4):
            delta = rng.uniform(-eta, eta, len(dep))
            q = centre.copy()
            q[dep] += delta
            u = _boundary_directions(pset, rng, 1)[0]
            db = c[rows] + chi * S[rows] @ u
            Mq, Mg = prover.forms.nominal(q), prover.forms.nominal(centre)
            lin_M = Mg + sum(d * m for d, m in zip(delta, dM))
            quad_M = lin_M + 0.5 * np.einsum("j,l,jlab->ab", delta, delta, H)
            assert np.linalg.norm(W @ (quad_M - lin_M) @ W.T, 2) <= cell.second_nominal * (1 + RTOL)
            assert np.linalg.norm(W @ (Mq - quad_M) @ W.T, 2) <= cell.third_nominal * (1 + RTOL)
            assert np.linalg.norm(W @ (Mq - lin_M) @ W.T, 2) <= cell.remainder_nominal * (1 + RTOL)
            Dq = prover.forms.delta(q) @ db
            Dg = prover.forms.delta(centre) @ db
            lin_D = Dg + sum(d * (a @ db) for d, a in zip(delta, dA))
            assert np.linalg.norm(W @ (Dq - lin_D) @ W.T, 2) <= cell.remainder_delta * (1 + RTOL)
            assert np.linalg.norm(W @ Mq @ W.T - np.eye(ur5.nv), 2) <= cell.rho * (1 + RTOL)
            assert np.linalg.norm(W @ Dq @ W.T, 2) <= (cell.first + cell.remainder_delta) * (1 + RTOL)
            Li = np.linalg.inv(np.linalg.cholesky(Mq))
            assert np.linalg.norm(Li @ Dq @ Li.T, 2) <= cell.bound * (1 + RTOL)
            # the oracle: CRBA of a plant carrying these parameters gives the same ΔM as the regressor
            full = pset.offset + chi * pset._sqrt @ u
            assert math.isclose(_whitened_error(ur5, _plant_model(ur5, base, pset, full), q),
                                float(np.linalg.norm(Li @ Dq @ Li.T, 2)), rel_tol=1e-6)


def test_the_expansion_constants_bound_the_derivatives_anywhere(ur5, pset):
    """At random configurations of the whole torus: ``K_M ≥ Σ_jkl ‖W_a ∂_j∂_k∂_l M̂ Wₐᵀ‖`` (third differences,
    h = 1e-3) and, for plants on the ellipsoid's boundary, ``K_Δ ≥ Σ_jl ‖W_a ∂_j∂_l ΔM Wₐᵀ‖`` (second differences);
    the O(h²) errors of the differences are far below the margin checked."""
    rng = np.random.default_rng(8)
    prover = TubeProver(pset, ur5, ur5.q0)
    dep, W = prover.dependent, prover.W_anchor
    rows = prover.forms.rows
    h = 1e-3
    for _ in range(3):
        q = ur5.q0.copy()
        q[dep] = rng.uniform(-np.pi, np.pi, len(dep))
        u = _boundary_directions(pset, rng, 1)[0]
        db = pset.offset[rows] + pset.radius * pset._sqrt[rows] @ u
        f = lambda x: W @ prover.forms.nominal(x) @ W.T  # noqa: E731
        g = lambda x: W @ (prover.forms.delta(x) @ db) @ W.T  # noqa: E731
        steps = {a: np.where(np.arange(q.size) == a, h, 0.0) for a in dep}
        third, second = 0.0, 0.0
        for a in dep:
            for b in dep:
                ea, eb = steps[a], steps[b]
                second += np.linalg.norm((g(q + ea + eb) - g(q + ea - eb) - g(q - ea + eb) + g(q - ea - eb))
                                         / (4 * h * h), 2)
                for k in dep:
                    ek = steps[k]
                    T = sum(sa * sb * sk * f(q + sa * ea + sb * eb + sk * ek)
                            for sa in (1, -1) for sb in (1, -1) for sk in (1, -1)) / (8 * h**3)
                    third += np.linalg.norm(T, 2)
        assert third <= prover.K_nominal * 0.999
        assert second <= prover.K_delta * 0.999


def test_bounds_over_a_tube_are_proven_labelled_and_reused(ur5, pset, tube, proof):
    """``bounds(region=)``: the tube proof's r0 (smaller than the proof for every configuration), proven, the tube
    named in the description; the second call reuses the proof."""
    unc = pset.bounds(ur5, region=tube)
    assert unc.proven and unc.confidence == 0.95
    assert unc.r0 == pytest.approx(proof.r0, rel=1e-12)
    assert unc.r0 < pset.r0_global()[0]
    assert "proven over the tube |q − yd(t)|∞ ≤ 0.03 rad for t ∈ [0, 0.5] s" in unc.description
    assert "valid while the error stays inside the tube" in unc.description
    assert pset.r0_over(ur5, tube) is pset.r0_over(ur5, tube)


def test_the_tube_admits_a_guarantee_only_inside_it(ur5, pset, tube):
    """``admits``: a start on the reference with matched velocity (bound = δ_H) is inside a tube wider than δ_H;
    a start 0.05 rad off is not inside a 0.03 rad tube."""
    unc = pset.bounds(ur5, region=tube)
    law = pr.RobustTracking(ur5, sigma=-4.0, omega=4.0, theta=1e-3, uncertainty=unc)
    on = pr.Guarantee.for_controller(law, np.zeros(ur5.nv), np.zeros(ur5.nv))
    assert on.ultimate < tube.width and tube.admits(on)
    off = pr.Guarantee.for_controller(law, np.full(ur5.nv, 0.05), np.zeros(ur5.nv))
    assert not tube.admits(off)


def test_bad_tubes_and_robots_say_what_is_wrong(ur5, pset, tube, tmp_path):
    with pytest.raises(InvalidParameterError, match=r"width must be .*tube's half-width per joint \[rad\]"):
        ConfigurationTube(tube.reference, 1.0, width=0.0)
    with pytest.raises(InvalidParameterError, match=r"duration must be ≥ 0"):
        ConfigurationTube(tube.reference, -1.0)
    with pytest.raises(InvalidParameterError, match=r"region= .* or configurations= .*not both"):
        pset.bounds(ur5, region=tube, configurations=[ur5.q0])
    with pytest.raises(InvalidParameterError, match=r"region must be a pinrobust.identification.ConfigurationTube"):
        pset.bounds(ur5, region=(0.1, 2.0))
    with pytest.raises(IdentificationError, match=r"would need at least \d+ cells of half-width 0\.05 rad in the 5 "
                                                  r"joints M depends on \(more than max_cells = 5\); pass a narrower tube"):
        prove_r0_over(pset, ur5, tube, max_cells=5)
    with pytest.raises(IdentificationError, match=r"half_width = 3 rad is too wide for this robot"):
        prove_r0_over(pset, ur5, tube, half_width=3.0, max_cells=10**9)
    with pytest.raises(InvalidParameterError, match=r"a cell's half-widths must be ≥ 0 \[rad\], got \[0\.05, -0\.001"):
        TubeProver(pset, ur5, ur5.q0).cell(ur5.q0, np.array([0.05, -1e-3, 0.05, 0.05, 0.05]))


PRISMATIC = """<robot name="slider">
  <link name="base"/>
  <link name="a"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>
    <origin xyz="0.1 0 0"/></inertial></link>
  <link name="b"><inertial><mass value="0.5"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>
    <origin xyz="0.1 0 0"/></inertial></link>
  <joint name="turn" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <joint name="slide" type="prismatic"><parent link="a"/><child link="b"/><origin xyz="0.2 0 0"/>
    <axis xyz="1 0 0"/><limit lower="-0.2" upper="0.2" effort="10" velocity="1"/></joint>
</robot>"""


def _urdf_robot_and_set(tmp_path, name: str, text: str, offset: float, sd: float):
    """A robot from URDF text and a diagonal set about its own parameters (centre × (1 + offset), relative sd)."""
    path = tmp_path / f"{name}.urdf"
    path.write_text(text)
    robot = pr.load_robot(str(path))
    base = BaseParameters.for_robot(robot)
    pi = base.layout.of(robot)
    beta = base.K @ pi
    return robot, ParameterSet(base, beta * (1 + offset), np.diag((sd * (np.abs(beta) + 1e-2)) ** 2), 0.9, pi)


def test_a_prismatic_joint_is_refused_by_name(tmp_path):
    robot, pset = _urdf_robot_and_set(tmp_path, "slider", PRISMATIC, 0.0, 1e-3)
    tube = ConfigurationTube(pr.Setpoint(np.zeros(robot.nv)), 1.0, 0.05)
    with pytest.raises(IdentificationError, match=r"needs revolute joints .* joint 'slide' is JointModelP"):
        prove_r0_over(pset, robot, tube)


def test_the_campaign_report_has_the_tube_rows_and_escapes_nothing_into_the_table():
    """The campaign's Markdown: a proven tube row with its numbers, a refused one with a short reason (no '|' from
    the error text breaks the table), and the tube's column in the tightening table."""
    from pinrobust.studies.identification_campaign import report

    def run(seed, tube):
        sub = {"verdict": "held", "ultimate": 1e-3, "max_error": 5e-2, "bound": math.nan}
        return {"seed": seed, "r0": 0.03, "r0_every_configuration": 0.09, "psi_margin": 2.0, "bound": 0.036,
                "bound_proven": 0.094, "continuous": sub, "zoh": sub, "sampled_law": sub, "tube": tube}

    cov = {"0.95": {"covered": 49, "trials": 50, "fraction": 0.98, "interval95": (0.89, 1.0)}}
    robot = {"base_parameters": 48, "excitation": {"condition_number": 6.0}, "coverage": cov, "apriori_bound": 2.76,
             "bound_median": 0.036, "tightening": 76.0, "seconds_median": 3.0, "seconds_max": 4.0}
    proven = {"width": 0.1, "r0": 0.0359, "cells": 3159, "seconds": 20.0, "bound": 0.0367, "admitted": True,
              "verdict": "held", "max_error": 1e-3, "ultimate": 7e-4}
    refused = {"width": 0.1, "r0": math.nan, "bound": math.nan,
               "refused": "the proof over the tube |q − yd(t)|∞ ≤ 0.1 rad would need 38431 cells of half-width 0.025 rad (...)"}
    text = report({"trials": 50, "duration": 60.0, "rate": 1000.0,
                   "robots": {"ur5": dict(robot, guarantee=[run(0, proven)]),
                              "panda": dict(robot, guarantee=[run(0, refused)])}})
    lines = text.splitlines()
    assert "| ur5 | 0 | 0.1 | 0.0359 | 3159, 20 s | 0.0367 | yes | 0.001, 0.0007, held |" in lines
    assert ("| panda | 0 | 0.1 | refused: too many cells for its light links (Proposition 4's limits) | — | — | — | — |"
            in lines)
    tightening = [line for line in lines if line.startswith("| ur5 | 2.76 |")][0]
    assert "| 0.0367 | 75.2× |" in tightening
    header = [line for line in lines if line.startswith("| robot | plant | tube width")][0]
    for line in lines[lines.index(header) + 2:lines.index(header) + 4]:
        assert line.count("|") == header.count("|"), line


def test_the_cells_cover_the_tube_and_split_cells_are_replaced(ur5, pset, tube, proof):
    """Every one of 3000 tube configurations (a third at the corners) lies in a leaf cell: unsplit, and with cells
    forced to split (split_tolerance 0, each joint halved at most once: the best-first loop replaces parents by
    their two halves until no cell can be split)."""
    rng = np.random.default_rng(21)
    points = tube_configurations(ur5, tube, rng, 3000)
    assert all(proof.covers(q) for q in points)
    split = prove_r0_over(pset, ur5, tube, split_tolerance=0.0, max_splits=1, max_cells=10**5)
    assert split.cells > proof.cells and split.half_width < proof.half_width
    assert all(split.covers(q) for q in points)
    assert split.r0 <= proof.r0 * (1 + RTOL)  # finer cells give a bound at least as tight


class _NoBound(pr.Sinusoid):
    def acceleration_bound(self):
        return None


def test_a_reference_without_an_acceleration_bound_is_labelled_and_a_nan_one_refused(ur5):
    ref = _NoBound(center=ur5.q0, amplitude=0.2, frequency=0.3)
    tube = ConfigurationTube(ref, 0.5, width=0.03)
    assert tube.assumed_between_samples
    assert "the reference has no acceleration bound: between its 200 samples it is assumed" in tube.describe()
    proven = ConfigurationTube(pr.Sinusoid(center=ur5.q0, amplitude=0.2, frequency=0.3), 0.5, width=0.03)
    assert not proven.assumed_between_samples and "assumed" not in proven.describe()

    class Broken(pr.Sinusoid):
        def __call__(self, t):
            y, v, a = super().__call__(t)
            return (y * np.nan if t > 0.2 else y), v, a

    with pytest.raises(InvalidParameterError, match=r"the reference is not finite at t = 0\.2\d* s .* finite reference"):
        ConfigurationTube(Broken(center=ur5.q0, amplitude=0.2), 0.5).points()


ONE_JOINT = """<robot name="one">
  <link name="base"/>
  <link name="a"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.02" izz="0.03" ixy="0" ixz="0" iyz="0"/>
    <origin xyz="0.1 0 0"/></inertial></link>
  <joint name="turn" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
</robot>"""


def test_a_robot_whose_mass_matrix_is_constant_gets_proposition_2(tmp_path):
    """One joint on the base: M does not depend on q, so the proof over any tube is Proposition 2 at one point."""
    robot, pset = _urdf_robot_and_set(tmp_path, "one", ONE_JOINT, 0.01, 1e-2)
    proof = prove_r0_over(pset, robot, ConfigurationTube(pr.Setpoint(np.zeros(1)), 1.0, 0.05))
    assert proof.cells == 1 and proof.r0 == pytest.approx(pset.r0_at(robot, np.array([2.0])), rel=1e-12)


def test_a_light_wrist_is_proven_over_a_narrow_tube():
    """The Panda (6 joints M depends on, a light wrist whose whitened mass matrix changes fast): the proof over a
    0.02 rad tube is finite, within the split tolerance of its largest centre value, well below the proof for every
    configuration, and above the whitened error of plants on the ellipsoid's boundary (their M from CRBA of a model
    carrying their parameters, the one Proposition 2 is attained along among them) at random tube points, corners
    included."""
    panda = pr.load_robot("panda", locked_joints=("panda_finger_joint1", "panda_finger_joint2"))
    base = BaseParameters.for_robot(panda)
    rng = np.random.default_rng(2)
    pi = base.layout.of(panda)
    beta = base.K @ pi
    sd = 1e-3 * (np.abs(beta) + 1e-3)
    pset = ParameterSet(base, beta + sd * rng.choice((-1.0, 1.0), beta.size), np.diag(sd**2), 0.95, pi)
    tube = ConfigurationTube(pr.Sinusoid(center=panda.q0, amplitude=0.1, frequency=0.5), 0.4, width=0.02)
    proof = prove_r0_over(pset, panda, tube)
    assert math.isfinite(proof.r0) and proof.largest_centre <= proof.r0 <= 1.25 * proof.largest_centre * (1 + RTOL)
    assert proof.r0 < 0.5 * pset.r0_global()[0]
    c, S, chi = pset.offset, pset._sqrt, pset.radius
    forms = _MassForms(pset, panda)  # the tube proof's ΔM and M̂, without its expansion
    rows = forms.rows
    worst = 0.0
    for q in tube_configurations(panda, tube, rng, 6):
        assert proof.covers(q)
        W = _inverse_factor(forms.nominal(q))
        GS = np.einsum("ab,bip,ji->ajp", W, forms.delta(q), W).reshape(panda.nv**2, -1) @ S[rows]
        attaining = np.linalg.svd(GS)[2][0]
        for u in [attaining, -attaining, *_boundary_directions(pset, rng, 2)]:
            r = _whitened_error(panda, _plant_model(panda, base, pset, c + chi * S @ u), q)
            assert r <= proof.r0 * (1 + RTOL)
            worst = max(worst, r)
    assert worst > 0.5 * proof.r0, "the attaining plants should use a sizeable part of the bound"
