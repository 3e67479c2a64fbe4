"""Scaling of the execution layer (:mod:`asm_envs.parallel`), measured and projected.

What ``asm-envs bench parallel`` runs. Measured, in one run, on real jobs of the
feedback-model benchmark (:mod:`feedback_models.bench`: one (family, primitive, fold) fit
each): the serial time and each job's own time, the process pool and Ray at a few worker
counts (as a speedup over that serial time, each from an empty output directory, with
results that must equal the serial ones bit for bit), the fixed start-up and the per-job
overhead of each backend (a probe of no-op jobs on 1 worker) and the serial share of the
full benchmark (loading the dataset, building and hashing its jobs). Projected from those
figures only: the wall time of the full model benchmark and of an RL preset's units on
many workers (:mod:`.model`: Amdahl's law with overheads, scheduled longest first).

Modules
-------
model     the projection: :func:`lpt_makespan`, :func:`project_wall_time`
measure   the overhead probe, the full benchmark's serial share, job numbers and quantiles
rl_units  the RL preset's unit times from finished units of earlier runs
run       one scaling run: measure, project, write results.json
tables    the Markdown tables of a results.json document
figures   scaling.png

Only :mod:`.model` and :mod:`.measure` are imported here: the overhead probe's job lives
in :mod:`.measure`, and a worker that unpickles it should pay the imports a real
benchmark job pays, no more.
"""

from .measure import (
    full_benchmark_serial_share,
    job_numbers,
    measure_overheads,
    probe_job,
    quantiles,
    resolve_budget,
)
from .model import lpt_makespan, project_wall_time

__all__ = ["full_benchmark_serial_share", "job_numbers", "lpt_makespan", "measure_overheads",
           "probe_job", "project_wall_time", "quantiles", "resolve_budget"]
