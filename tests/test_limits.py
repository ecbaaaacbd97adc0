"""RateLimits: the float fast path of the joint-rate ratios against its plain form."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from roverarm_drake.model.limits import RateLimits


@pytest.mark.parametrize(("rates_set", "upper_set", "lower_set"), list(itertools.product([False, True], repeat=3)))
def test_the_float_joint_rate_ratios_are_the_plain_forms_bit_for_bit(rates_set, upper_set, lower_set):
    generator = np.random.default_rng(11)
    n = 8
    limits = RateLimits(
        max_joint_rates=generator.uniform(0.5, 2.0, n) if rates_set else None,
        joint_upper=generator.uniform(0.5, 1.5, n) if upper_set else None,
        joint_lower=generator.uniform(-1.5, -0.5, n) if lower_set else None,
        position_horizon=0.2,
    )
    found = 0
    for _ in range(200):
        theta = generator.uniform(-1.7, 1.7, n)
        rates = generator.normal(scale=3.0, size=n)
        rates[0] = 0.0
        if upper_set:
            theta[1] = limits.joint_upper[1]  # at the limit: a bound of zero
        fast = limits.joint_rate_ratios(rates, theta)
        plain = limits.joint_rate_ratios_any_scalar(rates, theta)
        assert fast == [float(ratio) for ratio in plain]  # the same operations on floats: equal, not merely close
        found += len(fast)
    assert found > 0 or not (rates_set or upper_set or lower_set)  # not vacuous: limits were exceeded
