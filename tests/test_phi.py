"""The Φ objects (pinrobust.phi): each one's Φ, ΦΦᵀ, ‖Φ⁻¹‖ and whitening agree with their definitions."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr
from pinrobust.phi import Actuator, Cholesky, Identity, as_phi

PHIS = [Identity(), Cholesky(), Cholesky("exact"), Cholesky("gershgorin"), Actuator(np.linspace(5.0, 30.0, 6))]


@pytest.mark.parametrize("phi", PHIS, ids=repr)
def test_each_phi_is_consistent_with_its_matrix(ur5, rng, phi):
    """gram = ΦΦᵀ, inv_norm = ‖Φ⁻¹‖ (or an upper bound: the default, Gershgorin), whiten = the definitions (3.6)–(3.7)."""
    data = ur5.create_data()
    for _ in range(20):
        q = pin.randomConfiguration(ur5.model)
        M = pin.crba(ur5.model, data, q).copy()
        P = phi.matrix(M)
        # rounding: M̂ of the UR5 has κ ≲ 1e4, so inverses agree to ~1e-12 relative
        np.testing.assert_allclose(phi.gram(M), P @ P.T, rtol=1e-9, atol=1e-12)
        exact = np.linalg.norm(np.linalg.inv(P), 2)
        if phi == Cholesky() and phi.norm != "exact":  # an upper bound, certified (rounding included)
            assert phi.inv_norm(M) >= exact
            assert phi.inv_norm(M) <= exact * (1.1 if phi.norm == "bound" else 2.0)  # tight on the UR5
        else:
            assert phi.inv_norm(M) == pytest.approx(exact, rel=1e-9)
        dM = rng.normal(size=(6, 6))
        dM = 0.1 * (dM + dM.T)
        dN = rng.normal(size=6)
        Pi = np.linalg.inv(P)
        Minv = np.linalg.inv(M)
        r, psi = phi.whiten(M, dM, dN)
        assert r == pytest.approx(np.linalg.norm(Pi @ Minv @ dM @ P, 2), rel=1e-8)
        assert psi == pytest.approx(np.linalg.norm(Pi @ Minv @ dN), rel=1e-8)
        # the same two with the spectrum of M̂⁻¹ΔM (Φ-independent), from one call
        r2, psi2, lam = phi.whiten_with_spectrum(M, dM, dN)
        assert (r2, psi2) == pytest.approx((r, psi), rel=1e-12)
        np.testing.assert_allclose(lam, np.sort(np.linalg.eigvals(Minv @ dM).real), rtol=1e-8, atol=1e-12)


def test_as_phi_accepts_names_and_objects():
    assert as_phi("identity") == Identity() and as_phi("cholesky") == Cholesky()
    assert as_phi("actuator", q_weights=2.0) == Actuator(2.0)
    obj = Actuator([1.0, 2.0])
    assert as_phi(obj) is obj
    assert Cholesky() != Identity() and Actuator(1.0) != Actuator(2.0)
    assert Actuator(3.0).sized(4) == Actuator([3.0] * 4)


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: as_phi("qr"), r"phi must be a pinrobust.phi.Phi or one of \('identity', 'cholesky', 'actuator'\), got 'qr'"),
        (lambda: as_phi("actuator"), r"phi='actuator' \(Φ = M̂⁻¹Q, Remark 3.4\) needs q_weights"),
        (lambda: as_phi("cholesky", q_weights=1.0), r"q_weights is only used with phi='actuator'"),
        (lambda: as_phi(Cholesky(), q_weights=1.0), r"q_weights is only used with phi='actuator' \(given with a Cholesky\(\)"),
        (lambda: Cholesky("frobenius"), r"phi_norm must be one of \('bound', 'exact', 'gershgorin'\), got 'frobenius'"),
        (lambda: Actuator([1.0, -1.0]), r"q_weights must be > 0"),
        (lambda: Actuator("a"), r"q_weights must be numbers, got str 'a'"),
        (lambda: Actuator([1.0, 2.0]).sized(6), r"q_weights has shape \(2,\), expected \(\) or \(6,\)"),
    ],
)
def test_bad_phi_is_refused_with_a_message(call, message):
    with pytest.raises(pr.PinrobustError, match=message):
        call()


def test_controller_accepts_phi_objects_and_names_alike(ur5, rng):
    """A Φ object and its name give the same law, to the last bit."""
    unc = pr.Uncertainty(0.2, 1.0)
    q = pin.randomConfiguration(ur5.model)
    v, yd, yd_dot, yd_ddot = (rng.normal(size=6) for _ in range(4))
    for name, obj, kw in (("identity", Identity(), {}), ("cholesky", Cholesky(), {}),
                          ("actuator", Actuator(10.0), {"q_weights": 10.0})):
        by_name = pr.RobustTracking(ur5, -4, 4, 0.1, unc, phi=name, **kw)
        by_obj = pr.RobustTracking(ur5, -4, 4, 0.1, unc, phi=obj)
        assert by_name.phi == by_obj.phi and by_obj.phi.name == name
        np.testing.assert_array_equal(by_name.torque(q, v, yd, yd_dot, yd_ddot), by_obj.torque(q, v, yd, yd_dot, yd_ddot))
    gersh = pr.RobustTracking(ur5, uncertainty=unc, phi=Cholesky("gershgorin"))
    assert gersh.phi_norm == "gershgorin"
    assert pr.RobustTracking(ur5, uncertainty=unc, phi="cholesky", phi_norm="gershgorin").phi == gersh.phi
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"phi_norm is only used with phi='cholesky'"):
        pr.RobustTracking(ur5, uncertainty=unc, phi="identity", phi_norm="exact")
