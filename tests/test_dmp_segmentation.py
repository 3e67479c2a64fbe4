"""ZVC segmentation recovers synthetic boundaries."""

import numpy as np
import pytest

from asm_envs.dmp import segment_zero_velocity


def bell(t, t0, t1, amp):
    """Min-jerk velocity profile moving between t0 and t1 (zero outside)."""
    s = np.clip((t - t0) / (t1 - t0), 0, 1)
    return amp * 30 * s**2 * (1 - s) ** 2 / (t1 - t0)


@pytest.mark.parametrize("noise", [0.0, 0.0002])
def test_recovers_boundaries_within_20ms(noise):
    dt = 1 / 300
    t = np.arange(int(10 / dt)) * dt
    rng = np.random.default_rng(0)
    # scraping-like: z goes down 87 mm in [0.3, 2.6] s; y strokes 65 mm in [6.4, 10.0)
    vz = -bell(t, 0.3, 2.6, 0.087) + noise * rng.normal(size=t.size)
    vy = bell(t, 6.4, 9.6, 0.065) + noise * rng.normal(size=t.size)
    seg_z = segment_zero_velocity(vz, dt, speed_threshold=0.003)
    seg_y = segment_zero_velocity(vy, dt, speed_threshold=0.003)
    assert seg_z.shape == (1, 2) and seg_y.shape == (1, 2)
    assert seg_z.dtype.kind == "i"
    end_p1 = seg_z[0, 1] * dt
    start_p3 = seg_y[0, 0] * dt
    assert abs(end_p1 - 2.6) < 0.02, end_p1
    assert abs(start_p3 - 6.4) < 0.02, start_p3
    # the boundaries the pipeline does not use: 20 ms noise-free, 30 ms noisy
    tol = 0.02 if noise == 0 else 0.03
    assert abs(seg_z[0, 0] * dt - 0.3) < tol
    assert abs(seg_y[0, 1] * dt - 9.6) < tol


def test_drops_short_blips_and_handles_edges():
    dt = 0.01
    t = np.arange(500) * dt
    v = bell(t, 1.0, 1.1, 0.01) + bell(t, 2.0, 4.0, 0.5)
    seg = segment_zero_velocity(v, dt, speed_threshold=0.02, min_duration_s=0.3)
    assert seg.shape == (1, 2)
    assert abs(seg[0, 0] * dt - 2.0) < 0.03
    # moving from the first sample to the end
    seg2 = segment_zero_velocity(np.ones(200), dt, speed_threshold=0.1)
    np.testing.assert_array_equal(seg2, [[0, 200]])
    assert segment_zero_velocity(np.zeros(200), dt).shape == (0, 2)


def test_bad_arguments():
    with pytest.raises(ValueError, match="cutoff_hz"):
        segment_zero_velocity(np.zeros(100), 0.01, cutoff_hz=60.0)
    with pytest.raises(ValueError, match="velocity"):
        segment_zero_velocity(np.full(100, np.nan), 0.01)
    with pytest.raises(ValueError, match="dt"):
        segment_zero_velocity(np.zeros(100), 0.0)
