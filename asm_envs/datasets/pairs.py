"""Supervised pairs ``(dS, p, u, C_target)`` from a corrected demo (paper pipeline step 3).

For each primitive of a demo recorded while the robot executed the skill's nominal plan:

* ``C_target`` follows eq. OriDMPCouplingTermExtraction, from the demonstrated orientation
  against the nominal quaternion DMP's forcing term, computed at the 300 Hz pose rate;
* ``dS = S_actual - S_expected``, with ``S_expected`` the skill's sensor-trace DMP of the
  primitive evaluated at the same time since the primitive's start (phase-aligned, because
  all DMPs of a primitive share one canonical system and the executed plan has the
  primitive's nominal duration);
* ``p, u`` the phase at that time.

Before differentiation the recorded pose is low-pass filtered (zero-phase Butterworth,
``smoothing_hz``, 10 Hz by default, renormalising the quaternion): ``C_target`` needs the
second derivative of the orientation, and differencing a 300 Hz recording twice would
amplify the contact jitter above the band of any human correction.

Pairs are sampled at the tactile rate (100 Hz): tactile sample ``j`` was taken before
control step ``k = 3 j``, i.e. at the same instant as pose sample ``k``, so each pair uses
``C_target[k]``. The primitives are split at the executed plan's boundaries
(``Demo.plan_boundaries``), which are the exact phase origins of the DMPs; ZVC
segmentation is only needed for the nominal (teacher-driven) demos.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import butter, sosfiltfilt

from asm_envs.datasets.hdf5 import DemoRecord, PrimitivePairs, demo_id_for
from asm_envs.demos.records import Demo
from asm_envs.dmp import quat_fix_sign_flips
from asm_envs.skills import SkillMemory

PRIMITIVES = (1, 2, 3)


def primitive_bounds(demo: Demo) -> list[tuple[int, int]]:
    """Pose-sample ranges ``[start, stop)`` of primitives 1-3 from the executed plan."""
    b1, b2 = (int(b) for b in demo.plan_boundaries)
    n = demo.pose.shape[0]
    if not 0 < b1 < b2 < n:
        raise ValueError(
            f"plan_boundaries={demo.plan_boundaries!r} do not split a {n}-sample demo into "
            "three primitives; was it recorded by executing a plan?"
        )
    return [(0, b1), (b1, b2), (b2, n)]


def tactile_pose_index(demo: Demo) -> np.ndarray:
    """Pose-sample index of each tactile sample (same instant), shape (m,)."""
    dt = float(demo.t_pose[1] - demo.t_pose[0])
    k = np.rint(demo.t_tactile / dt).astype(np.int64)
    if np.any(np.abs(k * dt - demo.t_tactile) > 1e-6) or np.any(k >= demo.pose.shape[0]):
        raise ValueError("tactile samples are not aligned with pose samples")
    return k


def smooth_pose(pose: np.ndarray, dt: float, cutoff_hz: float | None) -> np.ndarray:
    """Zero-phase low-pass filter of a pose trajectory ``[x y z qw qx qy qz]`` (n, 7).

    The quaternion is filtered component-wise after repairing sign flips and renormalised:
    over the few degrees a scraping demo rotates this equals filtering on SO(3).
    """
    if cutoff_hz is None:
        return pose
    nyquist = 0.5 / dt
    if not 0 < cutoff_hz < nyquist:
        raise ValueError(f"cutoff_hz={cutoff_hz!r} is out of range; allowed: (0, {nyquist})")
    out = np.array(pose, dtype=np.float64)
    out[:, 3:] = quat_fix_sign_flips(out[:, 3:])
    sos = butter(2, cutoff_hz, fs=1.0 / dt, output="sos")
    out = sosfiltfilt(sos, out, axis=0)
    out[:, 3:] /= np.linalg.norm(out[:, 3:], axis=1, keepdims=True)
    return out


def extract_pairs(demo: Demo, skill: SkillMemory, *, smoothing_hz: float | None = 10.0
                  ) -> dict[int, PrimitivePairs]:
    """Supervised pairs of each primitive of one corrected demo.

    Parameters
    ----------
    demo : Demo
        A demo recorded while executing ``skill.plan()`` (any tilt, any mode).
    skill : SkillMemory
        The skill whose nominal DMPs and expected sensor traces define ``C_target`` and
        ``dS``. For a demo run in a drawn session, the skill with that session's own
        ``S_expected`` (:func:`asm_envs.demos.demo_expected_skill`; the same motion, so
        the same ``C_target`` and phase).
    smoothing_hz : float or None
        Cut-off of the zero-phase low-pass filter applied to the pose before ``C_target``
        is extracted [Hz]; None uses the raw recording.

    Returns
    -------
    dict of int to PrimitivePairs
        Keys 1, 2, 3.
    """
    dt = float(demo.t_pose[1] - demo.t_pose[0])
    k_tac = tactile_pose_index(demo)
    tactile = demo.tactile.astype(np.float64)
    pose = smooth_pose(demo.pose, dt, smoothing_hz)
    out: dict[int, PrimitivePairs] = {}
    for prim, (start, stop) in zip(PRIMITIVES, primitive_bounds(demo), strict=True):
        C_full = skill.coupling_target(pose[start:stop], prim)  # (stop-start, 3)
        sel = np.flatnonzero((k_tac >= start) & (k_tac < stop))
        t = (k_tac[sel] - start) * dt
        expected = skill.expected_tactile(prim)  # 100 Hz from the primitive's start
        t_exp = np.arange(expected.shape[0]) * skill.tactile_dt
        # Linear interpolation: a primitive need not start on a tactile sample.
        s_exp = np.stack(
            [np.interp(t, t_exp, expected[:, c]) for c in range(expected.shape[1])], axis=1
        )
        p, u = skill.phase(prim, t)
        out[prim] = PrimitivePairs(
            t=t, p=p, u=u, dS=tactile[sel] - s_exp, C_target=C_full[k_tac[sel] - start]
        )
    return out


def demo_record(demo: Demo, skill: SkillMemory | None, setting_index: int, *,
                smoothing_hz: float | None = 10.0) -> DemoRecord:
    """A dataset record of one demo: raw recordings, plus supervised pairs given a skill.

    Parameters
    ----------
    demo : Demo
        A corrected demo (executing ``skill.plan()``), or a nominal one with ``skill=None``.
    skill : SkillMemory or None
        None stores the raw recordings and the ZVC segments only (nominal demos).
    setting_index : int
        Index of the demo's setting in the dataset.
    smoothing_hz : float or None
        Pose filter cut-off for ``C_target`` [Hz], see :func:`extract_pairs`.
    """
    if skill is None:
        segments = np.asarray(demo.segments, dtype=np.int64)
        pairs: dict[int, PrimitivePairs] = {}
    else:
        bounds = primitive_bounds(demo)
        segments = np.array([0, bounds[1][0], bounds[2][0], bounds[2][1]], dtype=np.int64)
        pairs = extract_pairs(demo, skill, smoothing_hz=smoothing_hz)
    return DemoRecord(
        demo_id=demo_id_for(setting_index, demo.trial),
        roll_deg=float(demo.roll_deg),
        trial=int(demo.trial),
        setting_index=int(setting_index),
        seed=int(demo.seed),
        raw={
            "t_pose": demo.t_pose,
            "pose": demo.pose,
            "t_tactile": demo.t_tactile,
            "tactile": demo.tactile,
            "segments": segments,
            "metrics": demo.metrics,
        },
        primitives=pairs,
    )


__all__ = [
    "demo_record", "extract_pairs", "primitive_bounds", "smooth_pose", "tactile_pose_index"
]
