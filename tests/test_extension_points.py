"""One registration point per kind of extension: a family and a baseline, each one class or
function plus one registration line, run through the real paths.

Properties: a feedback-model family that is not torch-trained and not an RBF (a class
defined here, and one ``register_family`` line) runs through the benchmark's job path
(:func:`feedback_models.bench.run_job` and :func:`~feedback_models.bench.run_benchmark`,
with the quick budget), is tunable through its row's search space
(``asm-envs tune``), trains and predicts in ``asm-envs sim-to-real``, and its
files load through the class registry; an RL baseline (a ``train`` function defined here,
and one ``register_method`` line carrying its hyperparameters and its budget) runs
through :func:`baselines.benchmark.run_benchmark` with the smoke preset, with no entry in
``hyperparams.yml``, and its run record rebuilds its own policy factory. Both registries
refuse a second row under a taken name.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np
import pytest
import torch

import baselines.registry as method_registry
import feedback_models.registry as family_registry
from feedback_models.data import SupervisedSet, TrainingHistory
from feedback_models.metrics import nmse
from feedback_models.model import FeedbackModel, Monitor
from feedback_models.registry import Family, register_family
from feedback_models.search_space import Knob

FAMILY = "mean_c"
METHOD = "nominal_as_method"


@pytest.fixture
def registries(monkeypatch) -> Iterator[None]:
    """Registrations made in a test vanish after it (both row tables, the class registry)."""
    monkeypatch.setattr(FeedbackModel, "_by_family", dict(FeedbackModel._by_family))
    saved = [(live, dict(live)) for live in (family_registry._FAMILIES,
                                             method_registry._METHODS)]
    yield
    for live, rows in saved:
        live.clear()
        live.update(rows)


def _define_mean_coupling() -> type[FeedbackModel]:
    """The throwaway family class (defined per test: defining it registers it)."""

    class MeanCoupling(FeedbackModel):
        """Predicts ``(1 - shrink)`` times the training mean of C, whatever dS and phase."""

        family = "test_mean_coupling"

        def __init__(self, *, shrink: float = 0.0, seed: int = 0,
                     num_threads: int | None = None) -> None:
            super().__init__({"shrink": float(shrink)}, seed=seed, num_threads=num_threads)
            self.shrink = float(shrink)
            self._mean: np.ndarray | None = None

        def _fit(self, train: SupervisedSet, val: SupervisedSet,
                 monitor: Monitor | None) -> TrainingHistory:
            self._mean = (1.0 - self.shrink) * train.C.mean(axis=0)
            tr = nmse(self._predict_raw(train.dS, train.p, train.u), train.C)
            va = nmse(self._predict_raw(val.dS, val.p, val.u), val.C)
            return TrainingHistory(steps=[0], train_nmse=[tr], val_nmse=[va],
                                   best_step=np.zeros(va.shape, dtype=np.int64),
                                   best_val_nmse=va, stop_reason="closed_form")

        def _predict_raw(self, dS: np.ndarray, p: np.ndarray, u: np.ndarray) -> np.ndarray:
            return np.tile(self._fitted(self._mean), (dS.shape[0], 1))

        def _build_fast(self) -> dict[str, Any]:
            return {"mean": self._fitted(self._mean).copy()}

        def _predict_one_fast(self, fast: dict[str, Any], x: np.ndarray, p: float,
                              u: float) -> np.ndarray:
            return np.array(fast["mean"])

        def _get_state(self) -> dict[str, torch.Tensor]:
            return {"mean": torch.from_numpy(self._fitted(self._mean).copy())}

        def _set_state(self, state: Mapping[str, torch.Tensor]) -> None:
            self._mean = state["mean"].double().numpy().copy()

    return MeanCoupling


@pytest.fixture
def mean_family(registries) -> type[FeedbackModel]:
    cls = _define_mean_coupling()
    # The one registration line.
    register_family(Family(FAMILY, "Mean C", cls, trains=None,
                           search_space=(Knob("shrink", "uniform", (0.0, 1.0), "model"),)))
    return cls


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    from feedback_models.bench import write_synthetic_dataset

    path = tmp_path_factory.mktemp("ext") / "dataset.h5"
    return write_synthetic_dataset(path, settings_deg=(2.5, 10.0), demos_per_setting=3,
                                   durations_s=(0.5, 1.0, 1.0), seed=4)


def test_a_new_family_runs_through_the_benchmark_job_path(mean_family, dataset, tmp_path):
    from asm_envs.datasets import load_dataset
    from feedback_models.bench import QUICK_BUDGET, build_jobs, run_benchmark, run_job

    ds = load_dataset(dataset)
    job = build_jobs(ds, [FAMILY], [2], [0], 0, QUICK_BUDGET)[0]
    res = run_job(job)
    sets = job.sets
    mean = sets["train"].C.mean(axis=0)
    for split, d in sets.items():
        want = float(nmse(np.tile(mean, (d.n, 1)), d.C)[0])
        assert res.nmse["honest"][split] == pytest.approx(want, rel=1e-12)
    # Its fit never calls the monitor, so both protocols report the model it kept.
    assert res.nmse["paper_optimistic"] == res.nmse["honest"]
    assert res.info["stop_reason"] == "closed_form" and res.info["n_evals"] == 0
    assert res.weights is None  # no phase features: the figure's panel skips it

    doc = run_benchmark(dataset, tmp_path / "bench", families=[FAMILY, "pca_rbf"], prims=(2,),
                        n_folds=2, budget=QUICK_BUDGET, backend="serial", progress=False,
                        figures=False)
    cell = doc["results"][FAMILY]["2"]["gen"]
    assert len(cell["folds"]) == 2 and all(math.isfinite(v) for v in cell["folds"])
    assert "Mean C" in (tmp_path / "bench" / "table.md").read_text()
    # The model files of the family load through the class registry.
    model = family_registry.make_model(FAMILY, seed=1)
    model.fit(sets["train"], sets["val"])
    model.save(tmp_path / "m.pt")
    again = FeedbackModel.load(tmp_path / "m.pt")
    assert type(again) is mean_family
    np.testing.assert_array_equal(again.predict_one(sets["gen"].dS[0], 0.5, 0.1),
                                  model.predict_one(sets["gen"].dS[0], 0.5, 0.1))


def test_a_new_family_is_tuned_and_run_sim_to_real_through_its_row(mean_family, dataset,
                                                                     tmp_path):
    from asm_envs.cli import main
    from feedback_models import tune
    from feedback_models.bench import check_overrides

    assert FAMILY in tune.tunable_families()
    overrides = tune.to_overrides(FAMILY, {"shrink": np.float64(0.25)})
    assert overrides == {"model": {"shrink": 0.25}, "training": {}}
    assert check_overrides({FAMILY: overrides}) == {FAMILY: overrides}
    assert "shrink: uniform(0.0, 1.0)" in tune.describe_spaces()
    pytest.importorskip("ray")
    from ray.tune.search.sample import Float

    assert isinstance(tune.search_space(FAMILY)["shrink"], Float)

    out = tmp_path / "s2r"
    assert main(["sim-to-real", "--out", str(out), "--dataset", str(dataset), "--no-collect",
                 "--quick", "--no-randomized", "--families", FAMILY, "--no-figures",
                 "--no-progress"]) == 0
    doc = json.loads((out / "results.json").read_text())
    assert doc["family_labels"] == {FAMILY: "Mean C"}
    for prim in ("2", "3"):
        assert math.isfinite(doc["scores"]["primary"]["rf_first"][FAMILY][prim]["nmse"])


@dataclasses.dataclass(frozen=True)
class NominalFactory:
    """The baseline's own policy factory (a run record must rebuild it from its fields)."""

    name: str = "nominal"

    def __call__(self, env: Any) -> Any:
        from asm_envs.evaluation import builtin

        return builtin(self.name)(env)


def _train_nominal(ctx: Any) -> Any:
    """A baseline that learns nothing: the nominal plan, after the budget's 0 episodes."""
    from baselines.common import TrainOutput

    return TrainOutput(factory=NominalFactory(), env_id=ctx.env_id,
                       episodes=int(ctx.episodes), steps=0,
                       extra={"note": ctx.hp["method"]["note"]})


def test_a_new_baseline_runs_through_the_smoke_preset(registries, tmp_path):
    from baselines.benchmark import budgets_for, run_benchmark
    from baselines.config import get_preset
    from baselines.registry import Method, register_method

    # The one registration line: its train function, hyperparameters and budget.
    register_method(Method(METHOD, "reference", "the nominal plan, as a method",
                           _train_nominal, {"env_id": "asm_envs/TiltBoardScraping-v2",
                                            "n_timesteps": 0, "method": {"note": "row"}},
                           budgets={"smoke": 0},
                           factories={"nominal_test": f"{__name__}:NominalFactory"}))
    preset = dataclasses.replace(get_preset("smoke"), speed_steps=0)
    assert preset.budgets[METHOD] == 0
    assert budgets_for(preset, [METHOD])[METHOD]["hyperparams"]["method"] == {"note": "row"}
    docs = run_benchmark(preset, tmp_path, methods=[METHOD], workers=1, progress=False,
                         backend="serial")
    nominal = {(r["tilt_deg"], r["seed"]): r["misalignment_p3_mean_deg"]
               for r in docs[0]["records"]}
    run = docs[1]
    assert (run["method"], run["episodes"], run["extra"]) == (METHOD, 0, {"note": "row"})
    assert [r["tilt_deg"] for r in run["records"]] == [5.0, 12.0]
    for r in run["records"]:  # the same policy at the same tilt and seed
        assert r["misalignment_p3_mean_deg"] == nominal[(r["tilt_deg"], r["seed"])]
    # Its run record (asm-envs rl train's run.json) rebuilds its own factory, through its row.
    from baselines.common import TrainOutput
    from baselines.runner import load_run, save_run

    save_run(tmp_path / "run.json", TrainOutput(NominalFactory(), run["env_id"], 0, 0),
             method=METHOD, seed=0)
    doc, out = load_run(tmp_path / "run.json")
    assert doc["factory"] == {"kind": "nominal_test", "name": "nominal"}
    assert out.factory == NominalFactory()


def test_a_taken_name_is_refused(registries):
    from asm_envs.errors import ConfigError
    from baselines.registry import get_method, register_method
    from feedback_models.registry import get_family

    with pytest.raises(ConfigError, match="'pmnn_100' is already registered"):
        register_family(dataclasses.replace(get_family("pmnn_100"), cost=1))
    register_family(get_family("pmnn_100"))  # the same row again is no change
    with pytest.raises(ConfigError, match="'ppo' is already registered"):
        register_method(dataclasses.replace(get_method("ppo"), description="another"))
    with pytest.raises(ConfigError, match="not a registered family class"):
        register_family(Family("plain", "Plain", FeedbackModel))
