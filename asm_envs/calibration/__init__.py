"""Calibration against the authors' real robot data.

:mod:`.tactile_stats` computes one table of statistics for any tactile recording, real or
simulated, and checks it against the calibration bands; :mod:`.dataset_stats` turns the
real trial and simulated demo records into such recordings and compares the two.

:mod:`.real_trial` ships two real corrected scraping demonstrations of Sutanto et al.
(ICRA 2018; +2.5 deg, and another session's at about +6.25 deg) with their published
nominal DMPs, and reconstructs the expected sensor traces ``S_expected`` and deviations
``dS`` the authors' way. :mod:`.pattern` measures which electrodes carry ``dS`` and which
way (the mean-``dS`` pattern, its cosine, the strongest electrode's share, the finger
asymmetry, the fluctuation share, pinned electrodes). This package imports only numpy,
:mod:`asm_envs.dmp` and floor-0 modules.
"""

from .dataset_stats import SIM_CHANNEL_NAMES
from .pattern import (
    PATTERN_TARGETS,
    align_channels,
    fluctuation_share,
    format_pattern_rows,
    mean_ds_pattern,
    pattern_cosine,
    pattern_rows,
    pattern_statistics,
    pinned_fractions,
)
from .real_trial import (
    CHANNEL_NAMES,
    DEFAULT_TRIAL_PATH,
    DEFAULT_TRIAL_ROLL_DEG,
    HAND208_ROLL_DEG,
    HAND208_TRIAL_PATH,
    MODALITIES,
    PRIMITIVES,
    SHIPPED_TRIALS,
    ExpectedTraces,
    NominalDMP,
    RealPrimitive,
    RealTrial,
    authors_basis,
    authors_forcing,
    authors_phase,
    expected_traces,
    load_real_trial,
    unroll_sensor_dmp,
)
from .tactile_stats import BANDS, TactileRecording, band_report, tactile_statistics

__all__ = [
    "BANDS",
    "CHANNEL_NAMES",
    "DEFAULT_TRIAL_PATH",
    "DEFAULT_TRIAL_ROLL_DEG",
    "HAND208_ROLL_DEG",
    "HAND208_TRIAL_PATH",
    "MODALITIES",
    "PATTERN_TARGETS",
    "PRIMITIVES",
    "SHIPPED_TRIALS",
    "SIM_CHANNEL_NAMES",
    "ExpectedTraces",
    "NominalDMP",
    "RealPrimitive",
    "RealTrial",
    "TactileRecording",
    "align_channels",
    "authors_basis",
    "authors_forcing",
    "authors_phase",
    "band_report",
    "expected_traces",
    "fluctuation_share",
    "format_pattern_rows",
    "load_real_trial",
    "mean_ds_pattern",
    "pattern_cosine",
    "pattern_rows",
    "pattern_statistics",
    "pinned_fractions",
    "tactile_statistics",
    "unroll_sensor_dmp",
]
