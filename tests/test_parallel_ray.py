"""The Ray backend of asm_envs.parallel, and the same numbers on every backend.

One local 2-CPU Ray instance serves the whole module (starting Ray takes seconds); the
tests run against it and it is shut down at the end. Properties: order, storage and
failure reports as on the other backends; Ray retries a lost worker (``max_retries``)
but never a job that raised; a killed driver resumes without redoing a finished job;
the benchmark's results.json and a collected dataset are identical, bit for bit, on the
serial, process and Ray backends.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import numpy as np
import pytest

from asm_envs.parallel import Job, JobsFailedError, run_jobs

ray = pytest.importorskip("ray")

from test_parallel import (  # noqa: E402 - after the skip
    EXPECTED,
    TESTS,
    calls,
    fail_if,
    kill_midway_then_resume,
    make_jobs,
)


@pytest.fixture(scope="module")
def ray_cluster():
    """A local Ray instance with 2 CPUs for this module; its workers can import the tests."""
    path = os.pathsep.join(p for p in (str(TESTS), os.environ.get("PYTHONPATH")) if p)
    # address="local": a fresh instance even if another cluster runs on this machine.
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {"PYTHONPATH": path}})
    yield ray.get_runtime_context().gcs_address
    ray.shutdown()


def die_once(*, x: int, marker: str, log: str) -> dict[str, float]:
    """Kills its own worker process the first time (a lost worker), then succeeds."""
    with open(log, "a") as f:
        f.write(f"{x}\n")
    if not Path(marker).exists():
        Path(marker).touch()
        os._exit(1)
    return {"x": x, "value": x * x / 3.0}


def test_ray_results_in_order_and_failures_reported(ray_cluster, tmp_path):
    flag, log, out = tmp_path / "flag", tmp_path / "calls.log", tmp_path / "out"
    flag.touch()
    jobs = make_jobs(out, 4, delays=[0.5, 0.2, 0.0, 0.0])
    jobs[1] = Job(fail_if, {"x": 1, "flag": str(flag), "log": str(log)}, out / "job1.json")
    with pytest.raises(JobsFailedError) as info:
        run_jobs(jobs, "ray", workers=2, progress=False)
    (f,) = info.value.failures
    assert f.index == 1 and "x=1" in f.job and f.error == "ValueError: boom at x=1"
    assert "in fail_if" in f.traceback
    assert calls(log) == [1]  # an exception in our code is never retried
    assert info.value.results[0] == EXPECTED[0] and info.value.results[2:] == EXPECTED[2:4]
    flag.unlink()
    assert run_jobs(jobs, "ray", workers=2, progress=False) == EXPECTED[:4]
    assert calls(log) == [1, 1]


def test_ray_retries_a_lost_worker(ray_cluster, tmp_path):
    log = tmp_path / "calls.log"
    job = Job(die_once, {"x": 3, "marker": str(tmp_path / "m1"), "log": str(log)},
              tmp_path / "a.json")
    assert run_jobs([job], "ray", max_retries=1, progress=False) == [EXPECTED[3]]
    assert calls(log) == [3, 3]  # the lost worker's task ran again
    job = Job(die_once, {"x": 4, "marker": str(tmp_path / "m2"), "log": str(log)},
              tmp_path / "b.json")
    with pytest.raises(JobsFailedError, match=r"worker or node was lost \(after 0 retries\)"):
        run_jobs([job], "ray", max_retries=0, progress=False)


def test_killed_ray_driver_resumes_to_the_same_results(ray_cluster, tmp_path):
    kill_midway_then_resume(tmp_path, "ray", address=ray_cluster)


def test_an_unreachable_address_is_a_clear_error(tmp_path):
    # Ray is initialised (the module's instance) only while the fixture is active; this
    # test does not use it, so run in a subprocess-free way: check the message only.
    from asm_envs.parallel import _ray_connect

    class NoRay:
        @staticmethod
        def is_initialized() -> bool:
            return False

        @staticmethod
        def init(**kwargs: object) -> None:
            raise ConnectionError("Could not find any running Ray instance")

    with pytest.raises(ValueError, match=r"ray_address='10\.0\.0\.1:6379' could not be used "
                                         r".*ray start --head"):
        _ray_connect(NoRay, address="10.0.0.1:6379", workers=2)


# ------------------------------------------------------------- same numbers everywhere

#: results.json fields that legitimately differ between runs: wall times, the backend
#: and workers used, the command line and the output paths.
VOLATILE = re.compile(r"wall|time_s|^backend$|^ray_address$|^workers$|^command$|^files$|"
                      r"^job_results$")


def strip(obj):
    if isinstance(obj, dict):
        return {k: strip(v) for k, v in obj.items() if not VOLATILE.search(k)}
    if isinstance(obj, list):
        return [strip(v) for v in obj]
    return obj


def test_benchmark_results_are_identical_on_every_backend(ray_cluster, tmp_path):
    from feedback_models.bench import Budget, run_benchmark, write_synthetic_dataset

    data = write_synthetic_dataset(tmp_path / "dataset.h5", settings_deg=(2.5, 10.0),
                                   demos_per_setting=3, durations_s=(0.5, 1.0, 1.0), seed=2)
    # A torch family and a closed-form one, one fold: one job per worker. The time of
    # this test is the workers' start-up (torch imports), not the fits.
    budget = Budget(max_steps=40, eval_every=20, patience=2, ae_max_steps=20)
    docs = {}
    for backend in ("serial", "process", "ray"):
        docs[backend] = run_benchmark(
            data, tmp_path / backend, families=("pmnn_100", "pca_rbf"), prims=(2,),
            n_folds=1, budget=budget, backend=backend, workers=2, progress=False,
            figures=False)
        assert docs[backend]["metadata"]["backend"] == backend
    ref = strip(json.loads((tmp_path / "serial" / "results.json").read_text()))
    assert ref["results"]["pmnn_100"]["2"]["gen"]["folds"]  # something was measured
    for backend in ("process", "ray"):
        assert strip(json.loads((tmp_path / backend / "results.json").read_text())) == ref


def test_datasets_are_identical_on_every_backend(ray_cluster, tmp_path):
    from asm_envs.datasets.collection import collect_dataset
    from asm_envs.datasets.hdf5 import read_demos

    kw = dict(settings_deg=(0.0,), demos_per_setting=2, seed=4, mode="nominal",
              progress=False, workers=2)
    paths = {b: collect_dataset(tmp_path / b, backend=b, **kw)
             for b in ("serial", "process", "ray")}
    ref = read_demos(paths["serial"])
    assert len(ref) == 2
    for backend in ("process", "ray"):
        other = read_demos(paths[backend])
        assert [d.demo_id for d in other] == [d.demo_id for d in ref]
        for a, b in zip(ref, other, strict=True):
            assert a.raw.keys() == b.raw.keys()
            for key in a.raw:
                np.testing.assert_array_equal(a.raw[key], b.raw[key], err_msg=key)
