"""Open-loop replay: a predicted roll coupling term drives our quaternion DMP.

The model's prediction, one value per electrode update, is held over the 300 Hz rows
(:func:`hold_rows`) and added to the nominal forcing term of the published DMP, started
from the human's start state (:func:`replay`); the roll it produces is set against the
human's.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from asm_envs.constants import ROLL_AXIS
from asm_envs.datasets.real_pairs import RealCouplingTarget, relative_rotation
from asm_envs.dmp import QuaternionDMP

__all__ = ["hold_rows", "replay"]


def hold_rows(values: np.ndarray, update_rows: np.ndarray, n_rows: int) -> np.ndarray:
    """Hold one value per electrode update over the 300 Hz rows until the next update.

    Parameters
    ----------
    values : ndarray, shape (m, ...)
        One value per electrode update.
    update_rows : ndarray of int, shape (m,)
        First 300 Hz row of each update (``update_rows[0] = 0``).
    n_rows : int
        Number of 300 Hz rows of the primitive.

    Returns
    -------
    ndarray, shape (n_rows, ...)
    """
    runs = np.diff(np.append(update_rows, n_rows))
    return np.repeat(values, runs, axis=0)


def replay(ct: RealCouplingTarget, roll_c_rows: np.ndarray) -> dict[str, Any]:
    """Integrate our quaternion DMP with a predicted roll coupling term (open loop).

    Parameters
    ----------
    ct : RealCouplingTarget
        The primary target of the primitive (our convention): its ``forcing`` is the
        nominal forcing term, its start state the human's.
    roll_c_rows : ndarray, shape (n,)
        Roll coupling term on the 300 Hz rows, rad.

    Returns
    -------
    dict
        ``roll_deg`` (replayed roll relative to the nominal unroll, deg), ``human_deg``
        (the human's), and summaries: final and mean roll of both, RMS difference (deg).
    """
    n = ct.t.shape[0]
    C = np.zeros((n, 3))
    C[:, ROLL_AXIS] = roll_c_rows
    traj = QuaternionDMP().rollout(n, float(ct.t[1] - ct.t[0]), Q0=ct.Q[0], goal=ct.goal,
                                   tau=ct.tau, omega0=ct.omega[0], domega0=ct.domega[0],
                                   coupling=ct.forcing + C)
    roll = np.degrees(relative_rotation(traj.Q, ct.Q_nominal)[:, ROLL_AXIS])
    human = ct.roll_deviation_deg
    return {"roll_deg": roll, "human_deg": human,
            "final_replay_deg": float(roll[-1]), "final_human_deg": float(human[-1]),
            "mean_replay_deg": float(roll.mean()), "mean_human_deg": float(human.mean()),
            "rms_diff_deg": float(np.sqrt(np.mean((roll - human) ** 2)))}
