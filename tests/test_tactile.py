"""Properties of the BioTac-like electrode model (asm_envs.sim.tactile)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from asm_envs.sim import _kernel
from asm_envs.sim.tactile import (
    MAX_COUNT,
    N_ELECTRODES,
    BioTacArray,
    TactileConfig,
    default_pad_layout,
    load_electrodes,
)

# Electrode pairs that the published layout mirrors in y (1-6 <-> 11-16, 8 <-> 9), 0-based.
MIRROR = {i: i + 10 for i in range(6)} | {i + 10: i for i in range(6)} | {7: 8, 8: 7}


def mirror_index() -> np.ndarray:
    return np.array([MIRROR.get(k, k) for k in range(N_ELECTRODES)])


def quiet(**kw) -> TactileConfig:
    """No noise or drift, and a matched pair of fingers unless ``kw`` says otherwise: the
    geometry tests compare fingers with each other and with one-finger models."""
    kw.setdefault("finger_sensitivity", (1.0, 1.0))
    return TactileConfig(noise_std_counts=0.0, drift_std_counts=0.0, **kw)


def test_electrode_layout_is_metric_with_unit_normals():
    pos, nrm = load_electrodes()
    assert pos.shape == (19, 3) and nrm.shape == (19, 3)
    assert np.abs(pos).max() < 0.02  # mm were converted to m
    np.testing.assert_allclose(np.linalg.norm(nrm, axis=1), 1.0, atol=1e-12)
    # The contact face is -z: every electrode normal points away from +z.
    assert np.all(nrm[:, 2] < 0)
    # The layout is mirror-symmetric in y.
    flipped = pos[mirror_index()] * np.array([1, -1, 1])
    np.testing.assert_allclose(flipped, pos, atol=1e-9)


def test_pad_layout_lies_on_the_skin_surface():
    r = 0.007
    pos, nrm = default_pad_layout(6, 4, skin_radius_m=r)
    assert pos.shape == (24, 3)
    np.testing.assert_allclose(np.linalg.norm(nrm, axis=1), 1.0)
    body = pos[:, 0] <= 0
    np.testing.assert_allclose(np.hypot(pos[body, 1], pos[body, 2]), r)
    np.testing.assert_allclose(np.linalg.norm(pos[~body], axis=1), r)  # hemispherical cap
    # Normals are outward: along the radial direction of the surface.
    radial = pos.copy()
    radial[body, 0] = 0.0
    radial /= np.linalg.norm(radial, axis=1, keepdims=True)
    np.testing.assert_allclose(nrm, radial, atol=1e-12)
    assert np.all(pos[:, 2] < 0)


def linear(**kw) -> TactileConfig:
    """A quiet model with a wide film, so small loads stay in its linear range."""
    base = dict(film_counts=1000.0, divider_ratio=1.0, baseline_counts=(2000.0, 2050.0))
    return quiet(**(base | kw))


def test_response_is_zero_without_load_and_follows_the_film_law():
    pos, nrm = default_pad_layout()
    cfg = linear(divider_ratio=2.0, film_counts=600.0, baseline_counts=(1000.0, 1100.0))
    arr = BioTacArray(pos, nrm, cfg)
    zero = arr.response(np.zeros((2, len(pos))), np.zeros((2, 3)))
    np.testing.assert_array_equal(zero, 0.0)
    g, k = cfg.film_counts, cfg.divider_ratio
    f = np.zeros((1, len(pos)))
    f[0, 0] = 1.0
    one = BioTacArray(pos, nrm, cfg, n_fingers=1)
    # the drive of step 1, written out independently: g_n exp(-d^2 / 2 sigma^2) (m . n)^gamma
    e_pos, e_nrm = load_electrodes()
    d2 = ((e_pos - pos[0]) ** 2).sum(axis=1)
    align = np.clip(e_nrm @ nrm[0], 0.0, None) ** cfg.normal_power
    drive = cfg.normal_gain * np.exp(-d2 / (2 * cfg.kernel_sigma_m**2)) * align
    small = one.response(f * 1e-6, np.zeros((1, 3)))[0]
    np.testing.assert_allclose(small, drive * 1e-6, rtol=1e-5, atol=1e-12)  # gain 1
    for scale in (0.2, 1.0, 5.0):
        got = one.response(f * scale, np.zeros((1, 3)))[0]
        x = np.maximum(1.0 - drive * scale / g, 0.0)
        want = g * (1 + k) ** 2 / k * (1.0 / (1.0 + k * x) - 1.0 / (1.0 + k))
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
    # Convex: compressing by +D raises an electrode more than relieving by -D lowers it.
    kk = int(np.argmax(drive))
    scale = 0.5 * g / drive[kk]
    up = one.response(f * scale, np.zeros((1, 3)))[0, kk]
    down = -one.response(-f * scale, np.zeros((1, 3)))[0, kk]
    assert up > down > 0
    # A closed film saturates at G (1 + kappa); fully opened, it tends to -G (1 + kappa) / k.
    huge = arr.response(np.full((2, len(pos)), 1e6), np.zeros((2, 3)))
    np.testing.assert_allclose(huge.max(), cfg.response_range[0])
    assert huge.max() + cfg.baseline_counts[1] <= MAX_COUNT
    opened = one.response(-f * 1e6, np.zeros((1, 3)))[0, kk]
    assert -cfg.response_range[1] <= opened < -0.99 * cfg.response_range[1]


def test_default_electrode_range_fits_the_adc():
    cfg = TactileConfig()
    top, bottom = cfg.response_range
    lo, hi = cfg.baseline_counts
    assert lo - bottom >= 0 and hi + top <= MAX_COUNT


def test_torsion_loads_diagonal_lateral_electrodes():
    pos, nrm = default_pad_layout(5, 2, x_range_m=(-0.0145, -0.0001), half_angle_deg=12.0)
    arr = BioTacArray(pos, nrm, quiet(normal_gain=0.0, shear_gain=0.0, torsion_gain=1e4),
                      n_fingers=1)
    np.testing.assert_allclose(arr.face_normals[0], [0.0, 0.0, -1.0], atol=1e-12)
    # A pure moment about the face normal through the patch centre.
    c = arr.contact_centres[0]
    tau = np.array([[0.0, 0.0, -0.002]])  # about +z = -0.002 N m about the face normal -z
    resp = arr.response(np.zeros((1, len(pos))), np.zeros((1, 3)), tau)[0]
    np.testing.assert_allclose(arr.torsion(np.zeros((1, 3)), tau), [0.002])
    # electrodes 11 and 6 (0-based 10, 5) against 1 and 16 (0, 15)
    assert resp[10] * resp[5] > 0 and resp[0] * resp[15] > 0 and resp[10] * resp[0] < 0
    # the face electrodes 17-19 on the axis of the twist do not see it
    np.testing.assert_allclose(resp[16:19], 0.0, atol=1e-9)
    # a force through the centre gives no torsion about it
    force = np.array([[0.3, -0.2, -1.0]])
    np.testing.assert_allclose(arr.torsion(force, np.cross(c, force[0])[None]), [0.0],
                               atol=1e-15)


def test_per_finger_layouts_match_single_finger_models():
    a = default_pad_layout(5, 2, half_angle_deg=12.0, face_angle_deg=90.0)
    b = default_pad_layout(5, 2, half_angle_deg=12.0, face_angle_deg=-90.0)
    both = BioTacArray(np.stack([a[0], b[0]]), np.stack([a[1], b[1]]), quiet())
    rng = np.random.default_rng(5)
    f, t, q = rng.uniform(0, 1, (2, 10)), rng.normal(size=(2, 3)), rng.normal(size=(2, 3)) * 1e-3
    got = both.response(f, t, q)
    for i, lay in enumerate((a, b)):
        one = BioTacArray(*lay, quiet(), n_fingers=1)
        np.testing.assert_allclose(got[i], one.response(f[i:i + 1], t[i:i + 1],
                                                        q[i:i + 1])[0], rtol=1e-12)
    # a batch of samples equals sample-by-sample evaluation
    fb, tb = np.stack([f, 2 * f]), np.stack([t, -t])
    np.testing.assert_allclose(both.response(fb, tb)[1], both.response(2 * f, -t), rtol=1e-12)


def test_pressure_under_an_electrode_raises_it_most():
    pos, nrm = load_electrodes()
    # Pads exactly at the electrodes: pressing pad k must excite electrode k the most.
    arr = BioTacArray(pos, nrm, linear())
    for k in range(N_ELECTRODES):
        f = np.zeros((1, N_ELECTRODES))
        f[0, k] = 0.01
        resp = BioTacArray(pos, nrm, linear(), n_fingers=1).response(f, np.zeros((1, 3)))[0]
        assert int(np.argmax(resp)) == k
    assert arr.n_channels == 38


def test_mirrored_pressure_gives_mirrored_signals():
    pos, nrm = default_pad_layout(6, 4)
    arr = BioTacArray(pos, nrm, quiet(), n_fingers=1)
    rng = np.random.default_rng(3)
    forces = rng.uniform(0, 0.4, size=(1, len(pos)))
    # default_pad_layout orders pads (along, across) with across symmetric in angle.
    mirrored = forces.reshape(6, 4)[:, ::-1].reshape(1, -1)
    a = arr.response(forces, np.zeros((1, 3)))[0]
    b = arr.response(mirrored, np.zeros((1, 3)))[0]
    np.testing.assert_allclose(b, a[mirror_index()], rtol=1e-9, atol=1e-9)


def test_shear_moves_side_electrodes_in_opposite_directions():
    pos, nrm = default_pad_layout()
    arr = BioTacArray(pos, nrm, linear(shear_gain=120.0), n_fingers=1)
    e_pos, e_nrm = load_electrodes()
    # a small shear, where the film law is linear
    resp = arr.response(np.zeros((1, len(pos))), np.array([[0.0, 1e-6, 0.0]]))[0]
    flipped = BioTacArray(pos, nrm, linear(shear_gain=-120.0), n_fingers=1).response(
        np.zeros((1, len(pos))), np.array([[0.0, 1e-6, 0.0]]))[0]
    np.testing.assert_allclose(flipped, -resp, rtol=1e-6, atol=1e-15)  # the gain is signed
    plus_y = e_nrm[:, 1] > 0.5
    minus_y = e_nrm[:, 1] < -0.5
    assert np.all(resp[plus_y] > 0) and np.all(resp[minus_y] < 0)
    np.testing.assert_allclose(resp[plus_y].sum(), -resp[minus_y].sum(), rtol=1e-5)
    # Electrodes facing straight down (17-19) do not see lateral shear.
    np.testing.assert_allclose(resp[16:19], 0.0, atol=1e-12)


def test_lowpass_step_response_matches_first_order_solution():
    pos, nrm = default_pad_layout()
    cfg = quiet(lowpass_hz=5.0)
    arr = BioTacArray(pos, nrm, cfg)
    arr.reset(np.random.default_rng(0))
    zero_f, shear = np.zeros((2, len(pos))), np.zeros((2, 3))
    first = arr.sample(zero_f, shear)
    np.testing.assert_array_equal(first, np.rint(arr.baseline).ravel())
    step_f = np.full((2, len(pos)), 0.3)
    target = (arr.baseline + arr.response(step_f, shear)).ravel()
    alpha = 1.0 - math.exp(-2 * math.pi * cfg.lowpass_hz / cfg.rate_hz)
    for n in range(1, 40):
        got = arr.sample(step_f, shear)
        expect = target + (arr.baseline.ravel() - target) * (1 - alpha) ** n
        np.testing.assert_allclose(got, expect, atol=0.5 + 1e-9)


def test_counts_are_12_bit_integers_and_clip():
    pos, nrm = default_pad_layout()
    # resting values at the top of their allowed range, and a drive far past the film's
    # closing: the counts stay 12-bit integers (without noise the largest value is exactly
    # 4095.0 here, so this part alone cannot see the clip: the next test drives past it)
    top, _ = TactileConfig().response_range
    hi = MAX_COUNT - top
    arr = BioTacArray(pos, nrm, TactileConfig(baseline_counts=(hi - 95.0, hi)))
    arr.reset(np.random.default_rng(1))
    out = arr.sample(np.full((2, len(pos)), 1e4), np.zeros((2, 3)))
    assert out.dtype == np.int32 and out.shape == (38,)
    assert out.min() >= 0 and out.max() <= MAX_COUNT


@pytest.mark.parametrize("compiled", [
    False, pytest.param(True, marks=pytest.mark.skipif(
        not _kernel.enabled(), reason="numba not installed or off"))], ids=["numpy", "numba"])
def test_counts_sit_on_both_rails_where_the_unclipped_value_passes_them(compiled):
    """Noise of 3000 counts std around a mid-range signal passes 0 and 4095 on many samples.

    The unclipped reference repeats the model's arithmetic in plain numpy from the same
    generator: :meth:`BioTacArray.reset` draws the drift state, then each sample draws its
    drift innovations and then its noise, ``(2, n_fingers, 19)`` standard normals. Without
    drift and with a constant load the low-pass filter sits at its input from the first
    sample on, so a count is ``rint(baseline + response + noise z)``, clipped to [0, 4095].
    Both paths are checked: the numba kernel has its own clip.
    """
    pos, nrm = default_pad_layout()
    cfg = TactileConfig(noise_std_counts=3000.0, drift_std_counts=0.0)
    arr = BioTacArray(pos, nrm, cfg, compiled=compiled)
    n_samples, seed = 20, 3
    f = np.full((2, len(pos)), 0.2)
    shear, torque = np.zeros((2, 3)), np.zeros((2, 3))  # torques: the numba path needs them
    arr.reset(np.random.default_rng(seed))
    got = np.stack([arr.sample(f, shear, torque) for _ in range(n_samples)])
    assert got.dtype == np.int32

    rng = np.random.default_rng(seed)
    rng.normal(0.0, cfg.drift_std_counts, (2, N_ELECTRODES))  # reset's drift draw
    z = rng.standard_normal((n_samples, 2, 2, N_ELECTRODES))
    level = arr.baseline + arr.response(f, shear, torque)
    ref = np.rint(level + cfg.noise_std_counts * z[:, 1]).reshape(n_samples, -1)
    low, high = ref < 0, ref > MAX_COUNT
    # enough of each for the check to mean something (about 35 % below, 15 % above)
    assert low.sum() > 20 and high.sum() > 20
    np.testing.assert_array_equal(got[low], 0)
    np.testing.assert_array_equal(got[high], MAX_COUNT)
    inside = ~(low | high)
    np.testing.assert_array_equal(got[inside], ref[inside])


def test_noise_and_drift_statistics_match_config():
    pos, nrm = default_pad_layout()
    arr = BioTacArray(pos, nrm, TactileConfig(noise_std_counts=2.0, drift_std_counts=0.0))
    arr.reset(np.random.default_rng(7))
    f, s = np.full((2, len(pos)), 0.1), np.zeros((2, 3))
    x = np.stack([arr.sample(f, s) for _ in range(4000)]).astype(float)
    # Rounding adds 1/12 count^2 of variance to the electronic noise.
    assert np.sqrt(np.mean(x.var(axis=0))) == pytest.approx(math.sqrt(4 + 1 / 12), rel=0.05)
    cfg = TactileConfig(noise_std_counts=0.0, drift_std_counts=3.0, drift_time_constant_s=0.5)
    arr = BioTacArray(pos, nrm, cfg)
    arr.reset(np.random.default_rng(8))
    x = np.stack([arr.sample(f, s) for _ in range(6000)]).astype(float)
    # The OU drift is stationary with the configured std (filter barely attenuates it).
    assert np.sqrt(np.mean(x.var(axis=0))) == pytest.approx(3.0, rel=0.12)


def test_same_seed_same_counts_and_baselines_fixed_by_sensor_id():
    pos, nrm = default_pad_layout()
    f = np.random.default_rng(0).uniform(0, 0.3, (2, len(pos)))
    s = np.zeros((2, 3))
    runs = []
    for _ in range(2):
        arr = BioTacArray(pos, nrm)
        arr.reset(np.random.default_rng(42))
        runs.append(np.stack([arr.sample(f, s) for _ in range(20)]))
    np.testing.assert_array_equal(runs[0], runs[1])
    other = BioTacArray(pos, nrm, TactileConfig(sensor_id=1))
    assert not np.allclose(other.baseline, BioTacArray(pos, nrm).baseline)


def test_sample_sequence_equals_repeated_samples():
    pos, nrm = default_pad_layout(5, 2, half_angle_deg=12.0)
    rng = np.random.default_rng(11)
    T = 40
    f = rng.uniform(0, 0.8, (T, 2, len(pos)))
    t = rng.normal(0, 0.5, (T, 2, 3))
    q = rng.normal(0, 2e-3, (T, 2, 3))
    one, many = BioTacArray(pos, nrm), BioTacArray(pos, nrm)
    one.reset(np.random.default_rng(5))
    many.reset(np.random.default_rng(5))
    loop = np.stack([one.sample(f[i], t[i], q[i]) for i in range(T)])
    np.testing.assert_array_equal(many.sample_sequence(f[:25], t[:25], q[:25]), loop[:25])
    # the state carries on across calls, as across samples
    np.testing.assert_array_equal(many.sample_sequence(f[25:], t[25:], q[25:]), loop[25:])


def test_sample_before_reset_is_an_error():
    pos, nrm = default_pad_layout()
    with pytest.raises(RuntimeError, match="reset"):
        BioTacArray(pos, nrm).sample(np.zeros((2, len(pos))), np.zeros((2, 3)))


@pytest.mark.parametrize(
    ("kw", "name"),
    [
        ({"rate_hz": 0.0}, "rate_hz"),
        ({"kernel_sigma_m": -1.0}, "kernel_sigma_m"),
        ({"lowpass_hz": 80.0}, "lowpass_hz"),
        ({"noise_std_counts": -0.1}, "noise_std_counts"),
        ({"baseline_counts": (100.0, 300.0)}, "baseline_counts"),
        ({"baseline_counts": (3900.0, 4000.0)}, "baseline_counts"),
        ({"divider_ratio": 0.0}, "divider_ratio"),
        ({"film_counts": 0.0}, "film_counts"),
        ({"torsion_gain": float("nan")}, "torsion_gain"),
    ],
)
def test_bad_config_names_the_parameter(kw, name):
    with pytest.raises(ValueError, match=name):
        TactileConfig(**kw)


def test_bad_pad_shapes_are_rejected():
    pos, nrm = default_pad_layout()
    with pytest.raises(ValueError, match="pad_normals"):
        BioTacArray(pos, nrm[:-1])
    with pytest.raises(ValueError, match="n_across"):
        default_pad_layout(n_across=0)


def test_finger_sensitivity_and_electrode_gain_scale_the_drive_like_the_load():
    """The drive is linear in the loads, so scaling it per finger (or per electrode) equals
    scaling that finger's pad forces, fingertip force and torque by the same factor."""
    pos, nrm = default_pad_layout(5, 2, half_angle_deg=12.0)
    rng = np.random.default_rng(3)
    f, t, q = rng.uniform(0, 0.5, (2, len(pos))), rng.normal(size=(2, 3)) * 0.3, \
        rng.normal(size=(2, 3)) * 1e-3
    s = np.array([1.0, 0.3])
    unequal = BioTacArray(pos, nrm, quiet(finger_sensitivity=(1.0, 0.3)))
    matched = BioTacArray(pos, nrm, quiet())
    np.testing.assert_allclose(unequal.response(f, t, q),
                               matched.response(f * s[:, None], t * s[:, None], q * s[:, None]),
                               rtol=1e-12, atol=1e-9)
    # one electrode's gain: that channel equals the matched sensor under the scaled load, the
    # others are untouched
    gain = np.ones(2 * N_ELECTRODES)
    gain[5] = 0.5
    one = BioTacArray(pos, nrm, quiet(electrode_gain=tuple(gain)))
    got, ref = one.response(f, t, q), matched.response(f, t, q)
    half = matched.response(f * 0.5, t * 0.5, q * 0.5)
    np.testing.assert_allclose(got[0, 5], half[0, 5], rtol=1e-12)
    keep = np.ones((2, N_ELECTRODES), bool)
    keep[0, 5] = False
    np.testing.assert_allclose(got[keep], ref[keep], rtol=1e-12)
    # the compiled sample applies the same kernels: counts agree with the numpy path
    if unequal.compiled:
        ref_arr = BioTacArray(pos, nrm, quiet(finger_sensitivity=(1.0, 0.3)), compiled=False)
        for arr in (unequal, ref_arr):
            arr.reset(np.random.default_rng(1))
        np.testing.assert_array_equal(unequal.sample(f, t, q), ref_arr.sample(f, t, q))


def test_baseline_offsets_shift_the_resting_values_and_must_fit_the_adc():
    pos, nrm = default_pad_layout()
    base = BioTacArray(pos, nrm, quiet())
    off = np.linspace(-20.0, 20.0, 2 * N_ELECTRODES)
    moved = BioTacArray(pos, nrm, quiet(baseline_offset_counts=tuple(off)))
    np.testing.assert_allclose(moved.baseline, base.baseline + off.reshape(2, -1))
    with pytest.raises(ValueError, match="baseline_offset_counts"):
        BioTacArray(pos, nrm, quiet(baseline_offset_counts=(4000.0,) * (2 * N_ELECTRODES)))
    with pytest.raises(ValueError, match="electrode_gain"):
        BioTacArray(pos, nrm, quiet(electrode_gain=(1.0,) * 5))
    for kw in ({"finger_sensitivity": (1.0, 0.0)}, {"finger_sensitivity": "ab"},
               {"electrode_gain": (float("nan"),)}, {"baseline_offset_counts": ()}):
        with pytest.raises(ValueError, match=next(iter(kw))):
            TactileConfig(**kw)


def test_mirrored_mounting_swaps_the_lateral_electrodes():
    """``mounting="mirrored"`` puts electrode k where the layout's mirror image of k sits:
    a drag reads on each electrode what the same drag reads on its mirror partner in the
    manual's layout, and what the mirror-image drag reads on the electrode itself
    (docs/robot_grasp.md, the mounting ablation)."""
    pos, nrm = default_pad_layout()
    shear = np.zeros((1, 3))
    shear[0, 1] = 0.4
    none = np.zeros((1, len(pos)))
    plain = BioTacArray(pos, nrm, linear(), n_fingers=1)
    mirrored = BioTacArray(pos, nrm, linear(mounting="mirrored"), n_fingers=1)
    got = mirrored.response(none, shear)[0]
    np.testing.assert_allclose(got, plain.response(none, shear)[0][mirror_index()], atol=1e-9)
    np.testing.assert_allclose(got, plain.response(none, -shear)[0], atol=1e-9)
    assert np.abs(got - plain.response(none, shear)[0]).max() > 1.0
    with pytest.raises(ValueError, match="mounting"):
        TactileConfig(mounting="upside_down")

