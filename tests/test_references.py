"""pinrobust.references: each reference's derivatives are those of its yd, sample_into equals __call__,
special shapes (quintic rest, circle radius), and refused parameters or outputs."""

from __future__ import annotations

import numpy as np
import pytest

import pinrobust as pr
from conftest import assert_close


#: One of each reference, with non-trivial parameters (several components, phases, a tilted plane, a
#: start time).
REFERENCES = {
    "sinusoid": pr.Sinusoid([0.1, -0.2, 0.3], amplitude=[0.3, 0.1, 0.5], frequency=[0.5, 1.0, 0.2],
                            phase=[0.0, 0.4, -1.0]),
    "setpoint": pr.Setpoint([0.4, -1.0]),
    "quintic": pr.Quintic([0.0, 1.0, -0.5], [0.5, -1.0, 0.7], duration=1.5, t0=0.2),
    "circle": pr.Circle([0.1, 0.2, 0.3], 0.05, 0.4, u=[1, 1, 0], w=[0, 0.3, 1], phase=0.3),
}
#: Sample times [s]: before, inside and after the quintic's motion [0.2, 1.7], away from its ends
#: (where its third derivative jumps).
TIMES = (0.05, 0.37, 0.9, 1.3, 1.69, 2.5, 7.0)

Z6 = np.zeros(6)


@pytest.mark.parametrize("name", list(REFERENCES))
def test_each_reference_has_consistent_derivatives(name):
    """ẏd and ÿd against central differences of yd and ẏd, and ÿd against the second difference of yd.

    Steps and tolerances (absolute, for the parameters above):
    * first differences, h = 1e-5: truncation h²/6 max|y⁽³⁾| ≈ 1.7e-11 × 36 (the quintic's jerk) ≈ 6e-10
      for ẏd and h²/6 max|y⁽⁴⁾| ≈ 1.7e-11 × 160 (the 1 Hz sinusoid) ≈ 3e-9 for ÿd; rounding
      ε|y|/h ≈ 1e-11. Tolerance 1e-8 (observed ≤ 2.6e-9).
    * second difference, h = 1e-4: truncation h²/12 max|y⁽⁴⁾| ≈ 1.3e-7, rounding 4ε|y|/h² ≈ 5e-8.
      Tolerance 2e-6 (observed ≤ 1.8e-7).
    A wrong derivative (a missing 2π, factor or sign, a phase slip) is off by ≳ 1e-2.
    """
    ref = REFERENCES[name]
    h, H = 1e-5, 1e-4
    for t in TIMES:
        y, y_dot, y_ddot = ref(t)
        assert y.shape == y_dot.shape == y_ddot.shape == (ref.size,)
        np.testing.assert_allclose(y_dot, (ref(t + h)[0] - ref(t - h)[0]) / (2 * h), rtol=0, atol=1e-8)
        np.testing.assert_allclose(y_ddot, (ref(t + h)[1] - ref(t - h)[1]) / (2 * h), rtol=0, atol=1e-8)
        np.testing.assert_allclose(y_ddot, (ref(t + H)[0] - 2 * y + ref(t - H)[0]) / H**2, rtol=0, atol=2e-6)
    if name == "setpoint":  # the differences above are exactly 0 here: check the value itself
        y, y_dot, y_ddot = ref(3.0)
        np.testing.assert_array_equal(y, [0.4, -1.0])
        assert not np.any(y_dot) and not np.any(y_ddot)


@pytest.mark.parametrize("name", list(REFERENCES))
def test_sample_into_equals_call(name):
    """The allocation-free sample_into writes (yd, ẏd, ÿd) as __call__ returns them. Only the
    Sinusoid has its own (compiled) sample_into: the same formulas with libm's sin/cos and another
    order of the products, so it may differ by a few ulps (rtol 1e-15, atol 1e-15 near zero
    crossings); the others use the base class, which copies __call__'s arrays (equal to the bit)."""
    ref = REFERENCES[name]
    out = np.full((3, ref.size), np.nan)
    for t in TIMES + (-1.0, 123.456):
        ref.sample_into(t, out)
        expected = np.array(ref(t))
        if name == "sinusoid":
            np.testing.assert_allclose(out, expected, rtol=1e-15, atol=1e-15)
        else:
            np.testing.assert_array_equal(out, expected)
    out[:] = np.nan
    ref.sample_into(2, out)  # an integer time is a time
    np.testing.assert_allclose(out, np.array(ref(2.0)), rtol=1e-15, atol=1e-15)


@pytest.mark.parametrize(
    "ref",
    [
        pr.Circle([0.1, 0.2, 0.3], 0.05, 0.4, u=[1, 1, 0], w=[0, 0, 1], phase=0.3),
        pr.Quintic([0.0, 1.0], [0.5, -1.0], duration=1.5, t0=0.2),
        pr.Sinusoid([0.1, 0.2], amplitude=[0.3, 0.1], frequency=[0.5, 1.0]),
    ],
)
def test_reference_derivatives_match_finite_differences(ref):
    h = 1e-5
    for t in (0.1, 0.5, 0.9, 1.3, 1.69):
        y, yd, ydd = ref(t)
        assert_close(yd, (ref(t + h)[0] - ref(t - h)[0]) / (2 * h), rtol=1e-6, atol=1e-8, what="ẏd")
        assert_close(ydd, (ref(t + h)[1] - ref(t - h)[1]) / (2 * h), rtol=1e-6, atol=1e-6, what="ÿd")


def test_quintic_rests_at_both_ends():
    ref = pr.Quintic([0.0, 1.0], [0.5, -1.0], duration=1.5, t0=0.2)
    for t, where in ((0.0, [0.0, 1.0]), (0.2, [0.0, 1.0]), (1.7, [0.5, -1.0]), (5.0, [0.5, -1.0])):
        y, yd, ydd = ref(t)
        np.testing.assert_allclose(y, where, atol=1e-15)
        np.testing.assert_allclose(yd, 0, atol=1e-15)
        np.testing.assert_allclose(ydd, 0, atol=1e-12)


def test_circle_stays_on_its_circle():
    ref = pr.Circle([0.1, 0.2, 0.3], 0.05, 0.4, u=[1, 1, 0], w=[0, 0, 1])
    for t in np.linspace(0, 3, 7):
        assert np.linalg.norm(ref(t)[0] - ref.center) == pytest.approx(0.05, rel=1e-12)


class _WrongShape(pr.Reference):
    size = 6

    def __call__(self, t):
        return np.zeros(2), np.zeros(6), np.zeros(6)


def test_a_wrong_shape_reference_is_named_as_the_reference(ur5):
    with pytest.raises(pr.exceptions.ShapeError, match=r"reference\(0.0\) yd has shape \(2,\), expected \(6,\)"):
        pr.simulate(ur5, pr.ComputedTorque(ur5), _WrongShape(), duration=0.01)
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"reference must be a pinrobust Reference"):
        pr.simulate(ur5, pr.ComputedTorque(ur5), lambda t: (Z6, Z6, Z6), duration=0.01)


def test_references_whose_derivatives_overflow_are_refused():
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"Sinusoid: these parameters make the reference or its "
                                                       r"derivatives overflow"):
        pr.Sinusoid(Z6, 0.0, 1e160)
    with pytest.raises(pr.exceptions.InvalidParameterError, match=r"Quintic: these parameters make the reference"):
        pr.Quintic(Z6, Z6 + 1, duration=1e-300)


@pytest.mark.parametrize("ref", [
    pr.Sinusoid(center=[0.1, -0.2], amplitude=[0.3, 0.5], frequency=[0.3, 1.1], phase=[0.0, 1.0]),
    pr.Quintic([0.0, 1.0], [0.5, -1.0], duration=0.7, t0=0.1),
    pr.Circle([0.4, 0.0, 0.3], 0.1, frequency=0.5, u=[1.0, 1.0, 0.0], w=[-1.0, 1.0, 1.0]),
    pr.Setpoint([0.2, 0.3]),
], ids=["sinusoid", "quintic", "circle", "setpoint"])
def test_acceleration_bounds_hold_and_are_tight(ref):
    """``acceleration_bound()`` ≥ |ÿd_i(t)| on a fine grid, and within 1 % of the grid's maximum (0 for a setpoint)."""
    bound = ref.acceleration_bound()
    assert bound.shape == (ref.size,)
    acc = np.array([np.abs(ref(float(t))[2]) for t in np.linspace(0.0, 4.0, 20001)])
    assert np.all(acc <= bound * (1 + 1e-12) + 1e-15)
    assert np.all(acc.max(axis=0) >= 0.99 * bound - 1e-15)
