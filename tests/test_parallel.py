"""asm_envs.parallel.run_jobs on the serial and process backends (Ray: test_parallel_ray.py).

Properties: results come back in submission order and are stored atomically; a rerun
skips finished jobs and redoes damaged ones (with a warning); a job that raises is
reported with its arguments and traceback while the others finish; a run killed mid-way
resumes to the uninterrupted result without redoing a finished job; pool workers do not
outlive a driver killed on its own; bad arguments give
clear errors; ``import asm_envs`` imports neither Ray nor Optuna.

The job functions are module-level so spawned workers (and Ray workers) can import them.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from asm_envs.errors import ConfigError
from asm_envs.parallel import Job, JobsFailedError, run_jobs

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent


# ------------------------------------------------------------------ job functions


def square(*, x: int, delay_s: float = 0.0, log: str | None = None) -> dict[str, float]:
    """A seeded job: sleeps ``delay_s`` [s], appends ``x`` to ``log``, returns x**2 / 3."""
    time.sleep(delay_s)
    if log is not None:
        with open(log, "a") as f:
            f.write(f"{x}\n")
    return {"x": x, "value": x * x / 3.0}


def fail_if(*, x: int, flag: str, log: str) -> dict[str, float]:
    """Raises while the file ``flag`` exists (so a rerun can succeed)."""
    with open(log, "a") as f:
        f.write(f"{x}\n")
    if Path(flag).exists():
        raise ValueError(f"boom at x={x}")
    return {"x": x, "value": x * x / 3.0}


def sleep_and_record_pid(*, x: int, pids: str, delay_s: float) -> dict[str, int]:
    """Writes this worker's pid to ``pids/<x>``, then sleeps ``delay_s`` [s]."""
    Path(pids, str(x)).write_text(str(os.getpid()))
    time.sleep(delay_s)
    return {"x": x}


def calls(log: Path) -> list[int]:
    """The ``x`` of every call recorded in ``log``."""
    return [int(t) for t in log.read_text().split()] if log.exists() else []


def make_jobs(out: Path, n: int, *, log: Path | None = None,
              delays: list[float] | None = None) -> list[Job]:
    return [Job(square, {"x": i, "delay_s": (delays or [0.0] * n)[i],
                         "log": None if log is None else str(log)},
                out / f"job{i}.json", name=f"job {i}") for i in range(n)]


EXPECTED = [{"x": i, "value": i * i / 3.0} for i in range(6)]


# -------------------------------------------------------------------------- tests


@pytest.mark.parametrize("backend", ["serial", "process"])
def test_results_in_submission_order_and_stored(tmp_path, backend):
    # Later jobs finish first on the pool; the results still come back in order.
    jobs = make_jobs(tmp_path, 6, delays=[0.6, 0.4, 0.2, 0.0, 0.0, 0.0])
    res = run_jobs(jobs, backend, workers=2, progress=False)
    assert res == EXPECTED
    for i in range(6):
        assert json.loads((tmp_path / f"job{i}.json").read_text()) == EXPECTED[i]
    assert not list(tmp_path.glob(".*.tmp"))  # every write was atomic and completed


def test_rerun_skips_finished_jobs_and_redoes_a_damaged_result(tmp_path):
    log = tmp_path / "calls.log"
    out = tmp_path / "out"
    assert run_jobs(make_jobs(out, 6, log=log), "serial", progress=False) == EXPECTED
    assert calls(log) == list(range(6))
    (out / "job2.json").write_text('{"x": 2, "val')  # a torn file (not ours: atomic)
    with pytest.warns(UserWarning, match=r"job2\.json: not a readable JSON result"):
        again = run_jobs(make_jobs(out, 6, log=log), "serial", progress=False)
    assert again == EXPECTED
    assert calls(log) == [*range(6), 2]  # only the damaged one ran again


def test_a_failing_job_is_reported_and_the_others_finish(tmp_path):
    flag, log, out = tmp_path / "flag", tmp_path / "calls.log", tmp_path / "out"
    flag.touch()
    jobs = [Job(square, {"x": i}, out / f"job{i}.json") for i in range(4)]
    jobs[2] = Job(fail_if, {"x": 2, "flag": str(flag), "log": str(log)}, out / "job2.json",
                  name="the failing one")
    with pytest.raises(JobsFailedError) as info:
        run_jobs(jobs, "process", workers=2, progress=False)
    err = info.value
    assert [f.index for f in err.failures] == [2]
    f = err.failures[0]
    assert "the failing one" in f.job and "x=2" in f.job and f"flag='{flag}'" in f.job
    assert f.error == "ValueError: boom at x=2"
    assert "Traceback" in f.traceback and "in fail_if" in f.traceback
    assert "boom at x=2" in str(err) and "rerun the same command" in str(err)
    assert err.results[:2] == EXPECTED[:2] and err.results[2] is None
    assert sorted(p.name for p in out.glob("*.json")) == ["job0.json", "job1.json",
                                                          "job3.json"]
    flag.unlink()
    assert run_jobs(jobs, "process", workers=2, progress=False) == EXPECTED[:4]
    assert calls(log) == [2, 2]  # the failed job ran again, the others did not


_DRIVER = """
import sys
sys.path.insert(0, {tests!r})
from pathlib import Path
from asm_envs.parallel import run_jobs
from test_parallel import make_jobs
address = {address!r}
if address:
    import ray
    ray.init(address=address, log_to_driver=False,
             runtime_env={{"env_vars": {{"PYTHONPATH": {tests!r}}}}})
run_jobs(make_jobs(Path({out!r}), 6, log=Path({log!r}), delays=[0.4] * 6), {backend!r},
         workers=2, progress=False)
"""


def kill_midway_then_resume(tmp_path: Path, backend: str, address: str | None = None,
                            ) -> None:
    """SIGKILL a driver once 2 of 6 results exist, rerun here: same results, none redone.

    "None redone" is checked twice: the job log (every finished call appends its ``x``)
    and the stored files (an atomic rewrite would give a new inode and mtime).
    """
    out, log = tmp_path / "out", tmp_path / "calls.log"
    code = _DRIVER.format(tests=str(TESTS), out=str(out), log=str(log), backend=backend,
                          address=address)
    proc = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if len(list(out.glob("job*.json"))) >= 2:
            break
        time.sleep(0.02)
    assert proc.poll() is None, proc.stderr.read().decode()[-2000:] if proc.stderr else ""
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    time.sleep(1.0)  # let orphaned workers notice (a pool worker, a Ray task) and stop
    finished = sorted(int(p.stem[3:]) for p in out.glob("job*.json"))
    assert 2 <= len(finished) < 6, finished
    stats = {i: (st.st_ino, st.st_mtime_ns) for i in finished
             for st in [(out / f"job{i}.json").stat()]}
    started_before = calls(log)
    res = run_jobs(make_jobs(out, 6, log=log, delays=[0.0] * 6), backend, workers=2,
                   progress=False)
    assert res == EXPECTED
    rerun = calls(log)[len(started_before):]
    assert not set(rerun) & set(finished), (finished, rerun)  # no finished job redone
    assert sorted(rerun) == sorted(set(range(6)) - set(finished))
    assert {i: (st.st_ino, st.st_mtime_ns) for i in finished
            for st in [(out / f"job{i}.json").stat()]} == stats  # stored files untouched


@pytest.mark.parametrize("backend", ["serial", "process"])
def test_killed_run_resumes_to_the_same_results(tmp_path, backend):
    kill_midway_then_resume(tmp_path, backend)


class Unpicklable(Exception):
    """An exception that cannot be rebuilt from a pickle (a required keyword argument)."""

    def __init__(self, *, what: str) -> None:
        super().__init__(what)


def raise_at(*, x: int, at: int, log: str, portable: bool = True, delay_s: float = 0.0,
             ) -> dict[str, float]:
    """Sleeps ``delay_s`` [s], logs ``x``; raises at ``x == at`` (ValueError/Unpicklable)."""
    time.sleep(delay_s)
    with open(log, "a") as f:
        f.write(f"{x}\n")
    if x == at:
        raise ValueError(f"boom at x={x}") if portable else Unpicklable(what=f"x={x}")
    return {"x": x, "value": x * x / 3.0}


def _running(pid: int) -> bool:
    """True if ``pid`` is a live process (a zombie left for init to reap is not)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state not in ("Z", "X")


_LONE_DRIVER = """
import sys
sys.path.insert(0, {tests!r})
from pathlib import Path
from asm_envs.parallel import Job, run_jobs
from test_parallel import sleep_and_record_pid
run_jobs([Job(sleep_and_record_pid, {{"x": i, "pids": {pids!r}, "delay_s": 60.0}},
              Path({out!r}) / f"job{{i}}.json") for i in range(2)], "process", workers=2,
         progress=False)
"""


@pytest.mark.skipif(not Path("/proc/self/stat").is_file(), reason="needs /proc (Linux)")
def test_pool_workers_end_when_the_driver_alone_is_killed(tmp_path):
    # SIGKILL to the driver only, not its process group (the OOM killer's way): its
    # workers, busy in a 60 s job, must not outlive it.
    pids, out = tmp_path / "pids", tmp_path / "out"
    pids.mkdir()
    code = _LONE_DRIVER.format(tests=str(TESTS), pids=str(pids), out=str(out))
    proc = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None \
            and len(list(pids.iterdir())) < 2:
        time.sleep(0.02)
    assert proc.poll() is None, proc.stderr.read().decode()[-2000:] if proc.stderr else ""
    workers = [int(f.read_text()) for f in pids.iterdir()]
    assert len(workers) == 2 and all(_running(w) for w in workers)
    proc.kill()
    proc.wait()
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and any(_running(w) for w in workers):
        time.sleep(0.05)
    left = [w for w in workers if _running(w)]
    for w in left:  # leave no stray process even when the test fails
        os.kill(w, signal.SIGKILL)
    assert not left, f"pool workers {left} outlived their killed driver"
    assert not out.exists() or not list(out.glob("*.json"))  # no job got to finish


@pytest.mark.parametrize("backend", ["serial", "process"])
def test_fail_fast_starts_no_job_after_the_first_failure(tmp_path, backend):
    log, out = tmp_path / "calls.log", tmp_path / "out"
    # 0.2 s per job: the failure reaches the driver long before the pool could drain.
    jobs = [Job(raise_at, {"x": i, "at": 1, "log": str(log), "delay_s": 0.2},
                out / f"job{i}.json") for i in range(12)]
    with pytest.raises(JobsFailedError, match="were not started") as info:
        run_jobs(jobs, backend, workers=1, progress=False, fail_fast=True)
    err = info.value
    (f,) = err.failures
    assert f.index == 1 and isinstance(f.exception, ValueError)
    assert str(f.exception) == "boom at x=1"
    if backend == "serial":
        assert f.exception.__traceback__ is not None  # the object itself, traceback kept
    ran = calls(log)
    # One worker: job 0 finished, then job 1 failed. The pool had already handed up to
    # 3 more to its worker (the call queue holds workers + 1); those finish, no other.
    assert ran[:2] == [0, 1] and len(ran) <= (2 if backend == "serial" else 5), ran
    assert err.not_run == 12 - len(ran) and err.not_run >= 7
    assert sorted(p.name for p in out.glob("*.json")) == sorted(
        f"job{i}.json" for i in ran if i != 1)  # what ran is stored
    # An exception that cannot travel back from a worker is reported without the object.
    bad = [Job(raise_at, {"x": 0, "at": 0, "log": str(log), "portable": False})]
    with pytest.raises(JobsFailedError) as info:
        run_jobs(bad, backend, workers=1, progress=False, fail_fast=True)
    (f,) = info.value.failures
    assert f.error == "Unpicklable: x=0"
    assert (f.exception is not None) == (backend == "serial")


def test_bad_arguments_give_clear_errors(tmp_path):
    jobs = make_jobs(tmp_path, 2)
    with pytest.raises(ConfigError, match=r"backend='dask' is not supported; allowed: "
                                          r"\('serial', 'process', 'ray'\)"):
        run_jobs(jobs, "dask")
    with pytest.raises(ConfigError, match=r"workers=0 is out of range"):
        run_jobs(jobs, "process", workers=0)
    with pytest.raises(ConfigError, match=r"ray_address='auto' is not supported; allowed: "
                                          r"None unless backend='ray'"):
        run_jobs(jobs, "process", ray_address="auto")
    with pytest.raises(ConfigError, match=r"jobs\[1\]\.output=.*jobs\[0\] writes it too"):
        run_jobs([jobs[0], Job(square, {"x": 5}, jobs[0].output)], "serial")
    with pytest.raises(ConfigError, match=r"max_retries=-1"):
        run_jobs(jobs, "ray", max_retries=-1)
    assert not list(tmp_path.glob("*.json"))  # nothing ran


@pytest.mark.parametrize("command", [["benchmark"], ["collect"], ["rl", "benchmark"]])
def test_commands_reject_a_bad_backend_or_address(command, tmp_path, capsys):
    from asm_envs.cli import main

    extra = ["--preset", "smoke"] if command[0] == "rl" else []
    extra += ["--out", str(tmp_path / "out")]
    for args, msg in ((["--backend", "dask"], "invalid choice: 'dask'"),
                      (["--ray-address", "auto"], "--ray-address='auto' needs --backend ray"),
                      (["--workers", "0"], "--workers=0 is out of range")):
        with pytest.raises(SystemExit) as exit_info:
            main([*command, *extra, *args])
        assert exit_info.value.code == 2
        assert msg in capsys.readouterr().err
    assert not (tmp_path / "out").exists()  # refused before any work
    with pytest.raises(SystemExit) as exit_info:
        main([*command, "--help"])
    assert exit_info.value.code == 0
    text = " ".join(capsys.readouterr().out.split())  # argparse wraps the help text
    assert "--backend {serial,process,ray}" in text
    assert "--ray-address ADDR" in text and "ray start --head" in text


def test_import_asm_envs_imports_neither_ray_nor_optuna():
    code = ("import sys, asm_envs, asm_envs.parallel, asm_envs.datasets.collection; "
            "print(sorted(m for m in ('ray', 'optuna') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                       check=True)
    assert r.stdout.strip() == "[]"
