"""pinrobust.exceptions: package errors carry the data behind their message (r0 and its parts, both sides
of a bounds mismatch, the q of a singular mass matrix)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import pinrobust as pr


def test_errors_carry_their_data(ur5):
    """r0 ≥ 0.5 names the part responsible; bounds for another Φ or robot name both sides."""
    from pinrobust.exceptions import BoundsMismatchError, UncertaintyTooLargeError

    with pytest.raises(UncertaintyTooLargeError, match=r"r0 = 0.6 is outside \[0, 0.5\): the link inertia range") as err:
        pr.Uncertainty.from_scaling(ur5, (0.4, 1.2))
    assert err.value.r0 == pytest.approx(0.6) and err.value.parts["link inertia range"] == pytest.approx(0.6)
    assert isinstance(err.value, pr.exceptions.InvalidParameterError) and isinstance(err.value, ValueError)
    with pytest.raises(UncertaintyTooLargeError, match=r"r0 = 0.5 is outside .*improve the model") as err:
        pr.Uncertainty(0.5, 1.0)
    assert err.value.parts == {}
    with pytest.raises(UncertaintyTooLargeError, match=r"the payload range makes") as err:
        pr.UncertaintySet(ur5, mass=(0.9, 1.1)).bounds()  # no payload: fine
        loaded = pr.add_payload(ur5, "tool0", 1.0)
        pr.Uncertainty.from_scaling(loaded, (0.9, 1.1), payload_scale=(0.3, 1.0))
    assert err.value.parts["payload range"] == pytest.approx(0.7)
    proven = pr.Uncertainty.from_scaling(ur5, (0.8, 1.2))
    with pytest.raises(BoundsMismatchError, match=r"derived for Φ = cholesky .* uses phi='identity'") as err:
        pr.RobustTracking(ur5, uncertainty=proven, phi="identity")
    assert err.value.derived_for == pr.phi.Cholesky() and err.value.used_with == pr.phi.Identity()
    panda = pr.load_robot("panda", locked_joints=["panda_finger_joint1", "panda_finger_joint2"])
    with pytest.raises(BoundsMismatchError, match=r"derived for robot 'ur5' .* the controller's robot is 'panda'") as err:
        pr.RobustTracking(panda, uncertainty=proven)
    assert (err.value.derived_for, err.value.used_with) == ("ur5", "panda")


def _z():
    return np.zeros(6)


def test_mass_matrix_error_carries_q(ur5):
    """A model made singular after loading (a user's own edit) fails with q, in the law and the ψ̄_N bound."""
    broken = ur5.copy()
    for j in range(1, broken.model.njoints):
        broken.model.inertias[j] = pin.Inertia.Zero()
    unc = pr.Uncertainty.from_scaling(broken, (0.9, 1.1))
    law = pr.RobustTracking(broken, -4, 4, 0.5, unc)
    q = np.array(ur5.q0)
    with pytest.raises(pr.exceptions.MassMatrixError, match=r"not positive definite at q = \[.*expected a model whose every joint"):
        law.torque(q, _z(), q.copy(), _z(), _z())
    with pytest.raises(pr.exceptions.MassMatrixError) as info:
        unc.psi_n_bar(q, _z())
    np.testing.assert_array_equal(info.value.q, q)
