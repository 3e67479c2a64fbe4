"""``asm-envs drift``, run as a user would (about 1 min)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

#: ``asm-envs drift``, as a fresh process runs it.
DRIFT = [sys.executable, "-m", "asm_envs", "drift"]


@pytest.mark.slow
def test_the_same_machine_gives_the_same_bits_in_another_process(tmp_path):
    out = tmp_path / "drift"
    proc = subprocess.run(
        [*DRIFT, "--out", str(out),
         "--variants", "host", "host_again", "openblas_prescott", "--no-skill",
         "--no-progress", "--tilt-deg", "5"],
        cwd=tmp_path, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    doc = json.loads((out / "drift.json").read_text())
    again = doc["drift"]["host_again"]
    # determinism on one machine is bit-exact: a second process changes no bit
    assert again["demo"]["bit_identical"]
    assert again["demo"]["tactile_counts"] == 0.0 and again["demo"]["position_mm"] == 0.0
    for kind in ("oracle", "kernel_weights"):
        assert again[f"episode_{kind}"]["misalignment_deg"] == 0.0
    # every variant reports the same quantities, in physical units
    assert set(doc["drift"]["openblas_prescott"]) == set(again)
    assert (out / "drift.png").stat().st_size > 0 and "| host_again |" in proc.stdout
    # the record says how to rerun it, as the command it is now
    assert doc["command"].startswith(f"asm-envs drift --out {out} --variants host ")


def test_a_list_that_does_not_start_with_the_host_is_refused(tmp_path):
    proc = subprocess.run(
        [*DRIFT, "--out", str(tmp_path / "x"), "--variants", "numba_generic"],
        cwd=tmp_path, capture_output=True, text=True)
    assert proc.returncode == 2 and "starts with 'host'" in proc.stderr
    assert not (tmp_path / "x").exists()


def test_the_options_name_the_studys_variants(capsys):
    # the parser names them without importing the study (`asm-envs --help` stays light),
    # so its help and its checks must say what asm_envs.studies.drift_variants holds
    from asm_envs.cli import main
    from asm_envs.studies.drift_variants import DEFAULT_VARIANTS, VARIANTS

    with pytest.raises(SystemExit):
        main(["drift", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert f"(default: all of {', '.join(DEFAULT_VARIANTS)})" in text
    with pytest.raises(SystemExit) as exc:
        main(["drift", "--variants", "host", "no_such_variant"])
    assert exc.value.code == 2
    err = " ".join(capsys.readouterr().err.split())
    assert "invalid choice: 'no_such_variant'" in err
    assert all(repr(name) in err for name in VARIANTS)
