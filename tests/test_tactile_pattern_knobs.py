"""The physics knobs of issue 21's ablation: an asymmetric grasp and where torsion is taken.

Both are off by default since -v2 (the blade centred, torsion about the patch centre);
these tests check that each does what its docstring says, on both grasps.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from asm_envs.errors import ConfigError
from asm_envs.sim.scene import PINCH_AXES, V1_GRASP, SceneConfig, build_spec, pad_layout
from asm_envs.sim.tactile import BioTacArray, TactileConfig


def _edge_positions(cfg: SceneConfig) -> np.ndarray:
    model = build_spec(cfg).compile()
    return np.array([model.body_pos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY,
                                                      f"edge{k}")] for k in range(cfg.n_edge)])


@pytest.mark.parametrize("grasp", [{}, dict(V1_GRASP)], ids=["robot", "v1"])
def test_blade_offset_moves_the_blade_along_the_pinch_axis_only(grasp):
    centred = dataclasses.replace(SceneConfig(**grasp), blade_offset=0.0)
    axis = PINCH_AXES.index(centred.pinch_axis)
    moved = dataclasses.replace(centred, blade_offset=-0.004)
    d = _edge_positions(moved) - _edge_positions(centred)
    step = np.zeros(3)
    step[axis] = -0.004
    np.testing.assert_allclose(d, np.tile(step, (centred.n_edge, 1)), atol=1e-15)
    # the -v1 calibration sits at the adapter's face on finger 0's side
    if grasp:
        assert np.allclose(_edge_positions(SceneConfig(**grasp))[:, 1], -0.006, atol=1e-15)


def test_the_default_edge_is_centred_between_the_fingers():
    """-v2: the edge centred along the pinch (world x), its 7 spheres symmetric about 0."""
    x = _edge_positions(SceneConfig())[:, 0]
    np.testing.assert_allclose(x, -x[::-1], atol=1e-15)


@pytest.mark.parametrize("offset", [0.0061, -0.007, float("nan")])
def test_a_blade_outside_the_adapter_is_refused(offset):
    # the -v1 pinch along y: the adapter's half width there is 6 mm
    with pytest.raises(ConfigError, match="blade_offset"):
        SceneConfig(**{**V1_GRASP, "blade_offset": offset})
    # across the stroke it is 8 mm
    with pytest.raises(ConfigError, match="blade_offset"):
        SceneConfig(blade_offset=offset + np.sign(offset) * 0.002)


def _array(about: str, compiled: bool = False) -> BioTacArray:
    pos, nrm = pad_layout(SceneConfig())
    return BioTacArray(pos, nrm, TactileConfig(torsion_about=about), compiled=compiled)


def test_torsion_about_the_pressure_centre_ignores_a_shear_acting_where_the_skin_is_pressed():
    arr = _array("pressure_centre")
    n_pads = arr.n_pads
    f = np.zeros((2, n_pads))
    f[:, 0] = 3.0  # all load on one corner pad: the pressure centre is that pad
    shear = np.tile([0.8, 0.3, 3.0], (2, 1))
    # the torque of that force about the sensor origin, were it applied at the pad
    tau = np.cross(arr.pad_positions[:, 0], shear)
    assert np.allclose(arr.torsion(shear, arr.torque_about_pressure_centre(f, shear, tau)), 0.0,
                       atol=1e-15)
    # about the patch centre, the same load counts as a twist
    assert np.all(np.abs(_array("patch_centre").torsion(shear, tau)) > 1e-4)


def test_a_pure_moment_is_torsion_about_either_centre():
    arrs = [_array("patch_centre"), _array("pressure_centre")]
    f = np.zeros((2, arrs[0].n_pads))
    f[:, :] = 0.5  # uniform load: the pressure centre is the patch centre
    shear = np.zeros((2, 3))
    tau = arrs[0].face_normals * 2e-3  # 2 mN m about each face normal
    a, b = (x.response(f[None], shear[None], tau[None]) for x in arrs)
    np.testing.assert_allclose(a, b, atol=1e-12)


def test_the_compiled_and_numpy_paths_agree_about_the_pressure_centre():
    pytest.importorskip("numba")
    outs = []
    for compiled in (False, True):
        arr = _array("pressure_centre", compiled=compiled)
        arr.reset(np.random.default_rng(5))
        r = np.random.default_rng(1)
        seq = []
        for _ in range(20):
            f = r.uniform(0.0, 1.0, (2, arr.n_pads))
            t = r.normal(0.0, 0.5, (2, 3))
            q = r.normal(0.0, 2e-3, (2, 3))
            seq.append(arr.sample(f, t, q).copy())
        outs.append(np.array(seq))
    np.testing.assert_array_equal(outs[0], outs[1])


def test_a_bad_torsion_centre_is_refused():
    with pytest.raises(ConfigError, match="torsion_about"):
        TactileConfig(torsion_about="centroid")


@pytest.mark.parametrize("grasp", [{}, dict(V1_GRASP)], ids=["robot", "v1"])
def test_the_paint_lies_under_the_edge_whatever_the_blade_offset(grasp):
    """The demonstrator scrapes the strip with the edge: a blade off the adapter's centre
    moves the strip with it along the pinch, so an oracle scrapes all of it at any offset
    (issue 21). The strip's (x0, y0); the pinch runs along x in the robot's grasp."""
    from asm_envs.sim.simulator import ScrapingSim, SimConfig

    strips = {}
    for off in (0.0, -0.006):
        sim = ScrapingSim(SimConfig(scene=SceneConfig(**{**grasp, "blade_offset": off})))
        strips[off] = np.array([sim.paint.x0, sim.paint.y0])
    along = PINCH_AXES.index(SceneConfig(**grasp).pinch_axis)
    shift = np.zeros(2)
    shift[along] = -0.006
    np.testing.assert_allclose(strips[-0.006] - strips[0.0], shift, atol=1e-12)
