"""The pooled NMSE of several trials (issue 30, item 6): each trial weighted equally."""

from __future__ import annotations

import numpy as np
import pytest

from feedback_models.metrics import nmse, pooled_nmse


def test_equal_length_trials_pool_like_their_concatenation() -> None:
    rng = np.random.default_rng(0)
    t = [rng.normal(m, 1.0, (50, 2)) for m in (0.0, 3.0, -1.0)]
    p = [x + rng.normal(0.0, 0.5, x.shape) for x in t]
    np.testing.assert_allclose(pooled_nmse(p, t), nmse(np.concatenate(p), np.concatenate(t)),
                               rtol=1e-12)
    np.testing.assert_allclose(pooled_nmse(p[:1], t[:1]), nmse(p[0], t[0]), rtol=1e-12)


def test_hand_computed_two_trials_of_unequal_length() -> None:
    # trial a: target (0, 2), var 1, mean 1, pred 0 -> MSE 2
    # trial b: target (4, 4, 4, 4), var 0, mean 4, pred 5 -> MSE 1
    # pooled: mean MSE 1.5 over (mean var 0.5 + var of means (1, 4) = 2.25) = 1.5 / 2.75
    a_t, a_p = np.array([0.0, 2.0]), np.zeros(2)
    b_t, b_p = np.full(4, 4.0), np.full(4, 5.0)
    assert pooled_nmse([a_p, b_p], [a_t, b_t])[0] == pytest.approx(1.5 / 2.75, rel=1e-12)
    # the long trial does not outweigh the short one: the concatenation would differ
    assert nmse(np.r_[a_p, b_p], np.r_[a_t, b_t])[0] != pytest.approx(1.5 / 2.75)


def test_each_trials_mean_is_credited_and_zero_predictor_is_the_floor() -> None:
    t = [np.full(10, 1.0), np.full(30, -2.0)]
    # predicting each trial's (constant) target is exact; predicting 0 explains nothing
    # of the spread of the means
    assert pooled_nmse(t, t)[0] == 0.0
    zero = pooled_nmse([np.zeros(10), np.zeros(30)], t)[0]
    assert zero == pytest.approx((1.0 + 4.0) / 2 / np.var([1.0, -2.0]))


def test_bad_input_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="number"):
        pooled_nmse([], [])
    with pytest.raises(ValueError, match="number"):
        pooled_nmse([np.zeros(2)], [np.zeros(2), np.zeros(2)])
    with pytest.raises(ValueError, match="trial 0"):
        pooled_nmse([np.zeros(3)], [np.zeros(2)])
    with pytest.raises(ValueError, match="output dimensions"):
        pooled_nmse([np.zeros((2, 1)), np.zeros((2, 2))], [np.zeros((2, 1)), np.zeros((2, 2))])
