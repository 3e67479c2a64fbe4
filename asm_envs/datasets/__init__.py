"""Feedback datasets: supervised pairs ``(dS, p, u, C_target)`` built from corrected demos.

This floor sits above :mod:`asm_envs.skills` and :mod:`asm_envs.envs`: a pair needs the
skill (``S_expected``, the phase, the nominal DMPs for ``C_target``) and the Minari export
needs the env's observation, action and reward functions.

Public API
----------
load_dataset, FeedbackDataset, DemoRecord, PrimitivePairs, StackedPairs, DatasetError
    The HDF5 format (:mod:`.hdf5`): read, write, stack, leave-one-demo-out folds.
extract_pairs, demo_record, smooth_pose, primitive_bounds
    Supervised pairs of one demo (:mod:`.pairs`, paper pipeline step 3).
collect_dataset
    Resumable collection of a dataset file (:mod:`.collection`, pipeline steps 1 and 3).
setting_statistics, calibration_table, plot_datacard
    The data card (:mod:`.datacard`).
export_minari
    Export as a Minari dataset (:mod:`.minari_export`; needs the ``data`` extra).
real_pairs, real_coupling_target, RealCouplingTarget, channel_permutation, FINGER_MAPS
    The authors' real robot trial as supervised pairs (:mod:`.real_pairs`): a test set.
"""

from asm_envs.constants import ROLL_AXIS
from asm_envs.datasets.collection import DATASET_FILE, PARTS_DIR, collect_dataset
from asm_envs.datasets.datacard import calibration_table, plot_datacard, setting_statistics
from asm_envs.datasets.hdf5 import (
    FORMAT_VERSION,
    DatasetError,
    DemoRecord,
    FeedbackDataset,
    PrimitivePairs,
    StackedPairs,
    load_dataset,
    read_demos,
    read_metadata,
    write_dataset,
)
from asm_envs.datasets.minari_export import export_minari
from asm_envs.datasets.pairs import demo_record, extract_pairs, primitive_bounds, smooth_pose
from asm_envs.datasets.real_pairs import (
    FINGER_MAPS,
    RealCouplingTarget,
    channel_permutation,
    real_coupling_target,
    real_pairs,
)

__all__ = [
    "DATASET_FILE",
    "FINGER_MAPS",
    "FORMAT_VERSION",
    "PARTS_DIR",
    "ROLL_AXIS",
    "DatasetError",
    "DemoRecord",
    "FeedbackDataset",
    "PrimitivePairs",
    "RealCouplingTarget",
    "StackedPairs",
    "calibration_table",
    "channel_permutation",
    "collect_dataset",
    "demo_record",
    "export_minari",
    "extract_pairs",
    "load_dataset",
    "plot_datacard",
    "primitive_bounds",
    "read_demos",
    "read_metadata",
    "real_coupling_target",
    "real_pairs",
    "setting_statistics",
    "smooth_pose",
    "write_dataset",
]
