"""Sim-to-real check: feedback models trained on the simulation, tested on real trials.

Each family is trained on each simulated dataset with the benchmark's model and budget
and predicts the roll coupling term of every real corrected demonstration from its real
dS and phase; the real coupling term is a test set that no model, knob or selection
sees. ``asm-envs sim-to-real`` runs it (its ``--help`` and ``docs/sim_to_real.md``
describe the protocol). Split by job:

* :mod:`.protocol` -- the fixed choices: targets, primitives, goal and replay family,
  the result's finger map;
* :mod:`.trials` -- the real trials with their tilts (:func:`resolve_trials`), loaded,
  and their targets and model inputs (:func:`real_trial_data`);
* :mod:`.datasets` -- the simulated training sets (default, session-randomised, wide),
  collected if missing (:func:`load_datasets`);
* :mod:`.training` -- every family trained on every dataset, predicting every trial
  (:func:`train_and_predict`);
* :mod:`.metrics` -- :func:`scores`, :func:`pooled_scores`, :func:`goal_checks`,
  :func:`trace_stats`;
* :mod:`.teacher` -- the teacher's coupling term at a trial's tilt (:func:`teacher_near`);
* :mod:`.replay` -- the open-loop replay through our quaternion DMP (:func:`replay`);
* :mod:`.tables` and :mod:`.figures` -- ``table.md`` and the PNG figures;
* :mod:`.run` -- :func:`load_inputs` and :func:`run_sim_to_real`, the whole check.
"""

from .datasets import (
    DATASET_FLAGS,
    DEFAULT_DATASET,
    DEFAULT_RANDOMIZED,
    DEFAULT_WIDE,
    WIDE_SETTINGS_DEG,
    extra_dataset,
    load_datasets,
)
from .figures import figure_curves, plot_figures
from .metrics import goal_checks, pooled_scores, scores, trace_stats
from .protocol import (
    GOAL_FAMILY,
    GOAL_NMSE_MAX,
    MAP_ROLES,
    PLOTTED_ELECTRODE,
    PRIMS,
    REPLAY_FAMILY,
    RESULT_MAP,
    TARGETS,
    TILT_ATOL_DEG,
)
from .replay import hold_rows, replay
from .run import SimToRealInputs, load_inputs, run_sim_to_real
from .tables import format_goals, format_tables
from .teacher import teacher_near, teacher_settings, teacher_stats
from .training import Predictions, train_and_predict
from .trials import (
    RealTrialData,
    TrialSpec,
    default_trials,
    load_trials,
    real_trial_data,
    resolve_trials,
    shipped_trial,
)

__all__ = [
    "DATASET_FLAGS",
    "DEFAULT_DATASET",
    "DEFAULT_RANDOMIZED",
    "DEFAULT_WIDE",
    "GOAL_FAMILY",
    "GOAL_NMSE_MAX",
    "MAP_ROLES",
    "PLOTTED_ELECTRODE",
    "PRIMS",
    "REPLAY_FAMILY",
    "RESULT_MAP",
    "TARGETS",
    "TILT_ATOL_DEG",
    "WIDE_SETTINGS_DEG",
    "Predictions",
    "RealTrialData",
    "SimToRealInputs",
    "TrialSpec",
    "default_trials",
    "extra_dataset",
    "figure_curves",
    "format_goals",
    "format_tables",
    "goal_checks",
    "hold_rows",
    "load_datasets",
    "load_inputs",
    "load_trials",
    "plot_figures",
    "pooled_scores",
    "real_trial_data",
    "replay",
    "resolve_trials",
    "run_sim_to_real",
    "scores",
    "shipped_trial",
    "teacher_near",
    "teacher_settings",
    "teacher_stats",
    "trace_stats",
    "train_and_predict",
]
