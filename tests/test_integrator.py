"""bicycle.integrator: order, error control, exact step ends, events, state restore."""

from __future__ import annotations

import math

import pytest

from bicycle.integrator import DormandPrince, IntegrationError


def oscillator(_t, y):
    return [y[1], -y[0]]


def test_fifth_order_convergence():
    """Fixed steps on y' = y: halving h divides the global error by about 2**5."""
    errors = []
    for n in (10, 20, 40):
        dp = DormandPrince(lambda _t, y: [y[0]], 0.0, [1.0], h0=1.0 / n)
        for _ in range(n):
            y_new, f_new = dp.single_step(1.0 / n)
            dp.t, dp.y, dp.f = dp.t + 1.0 / n, y_new, f_new
        errors.append(abs(dp.y[0] - math.e))
    ratios = [errors[i] / errors[i + 1] for i in range(2)]
    assert all(28 < r < 36 for r in ratios), ratios


@pytest.mark.parametrize("rtol", [1e-6, 1e-9, 1e-12])
def test_error_control_meets_tolerance(rtol):
    dp = DormandPrince(oscillator, 0.0, [0.0, 1.0], rtol=rtol, atol=rtol)
    dp.advance_to(10.0)
    assert abs(dp.y[0] - math.sin(10.0)) < 50 * rtol
    assert abs(dp.y[1] - math.cos(10.0)) < 50 * rtol


def test_advance_lands_exactly_on_end_times():
    dp = DormandPrince(oscillator, 0.0, [0.0, 1.0], rtol=1e-8)
    for k in range(1, 101):
        t = k * 0.0137
        dp.advance_to(t)
        assert dp.t == t


def test_tiny_and_large_communication_steps_agree():
    a = DormandPrince(oscillator, 0.0, [0.0, 1.0], rtol=1e-10, atol=1e-12)
    b = DormandPrince(oscillator, 0.0, [0.0, 1.0], rtol=1e-10, atol=1e-12)
    for k in range(1, 20001):
        a.advance_to(k * 1e-4)
    b.advance_to(2.0)
    assert abs(a.y[0] - b.y[0]) < 1e-9 and abs(a.y[0] - math.sin(2.0)) < 1e-9


def test_event_location():
    """y = sin t first exceeds 0.5 at t = pi/6."""
    dp = DormandPrince(oscillator, 0.0, [0.0, 1.0], rtol=1e-10, atol=1e-12)
    hit = dp.advance_to(5.0, event=lambda _t, y: y[0] - 0.5)
    assert hit
    assert abs(dp.t - math.pi / 6) < 1e-8
    assert dp.y[0] >= 0.5 - 1e-9


def test_no_event_when_not_crossed():
    dp = DormandPrince(oscillator, 0.0, [0.0, 1.0])
    assert not dp.advance_to(1.0, event=lambda _t, y: y[0] - 2.0)
    assert dp.t == 1.0


def test_state_restore_reproduces_bit_for_bit():
    dp = DormandPrince(oscillator, 0.0, [0.3, 1.0], rtol=1e-8)
    dp.advance_to(1.234)
    saved = dp.get_state()
    dp.advance_to(3.0)
    first = list(dp.y)
    dp.set_state(saved)
    dp.advance_to(3.0)
    assert dp.y == first


def test_non_finite_derivative_raises():
    with pytest.raises(IntegrationError, match="non-finite"):
        DormandPrince(lambda _t, _y: [math.nan], 0.0, [1.0])


def test_blow_up_raises_instead_of_looping():
    dp = DormandPrince(lambda _t, y: [y[0] ** 2], 0.0, [1.0], rtol=1e-8)
    with pytest.raises(IntegrationError):
        dp.advance_to(2.0)  # y = 1 / (1 - t) blows up at t = 1


@pytest.mark.parametrize("bad", [0.0, -1e-6, math.nan])
def test_bad_tolerance(bad):
    with pytest.raises(ValueError, match="rtol"):
        DormandPrince(oscillator, 0.0, [0.0, 1.0], rtol=bad)


def test_going_backwards_is_an_error():
    dp = DormandPrince(oscillator, 1.0, [0.0, 1.0])
    with pytest.raises(ValueError, match="before"):
        dp.advance_to(0.5)
