"""Calibration against the authors' real robot data.

:mod:`.tactile_stats` computes one table of statistics for any tactile recording, real or
simulated, and checks it against the calibration bands; :mod:`.dataset_stats` turns the
real trial and simulated demo records into such recordings and compares the two.

:mod:`.real_trial` ships one real corrected scraping demonstration of Sutanto et al.
(ICRA 2018) with its published nominal DMPs, and reconstructs the expected sensor traces
``S_expected`` and deviations ``dS`` the authors' way. This package imports only numpy,
:mod:`asm_envs.dmp` and :mod:`asm_envs._checks`.
"""

from .real_trial import (
    CHANNEL_NAMES,
    DEFAULT_TRIAL_PATH,
    MODALITIES,
    PRIMITIVES,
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
    "MODALITIES",
    "PRIMITIVES",
    "ExpectedTraces",
    "NominalDMP",
    "RealPrimitive",
    "RealTrial",
    "TactileRecording",
    "authors_basis",
    "authors_forcing",
    "authors_phase",
    "band_report",
    "expected_traces",
    "load_real_trial",
    "tactile_statistics",
    "unroll_sensor_dmp",
]
