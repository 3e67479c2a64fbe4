"""RL baselines of asm-envs: trial-and-error RL against learning from demonstrations.

The top floor of the project: it may import :mod:`asm_envs` and :mod:`feedback_models`,
and nothing below imports it. Every method trains through Stable-Baselines3, ``cma`` or
our own PI2 (:mod:`baselines.pi2`), and every trained run is evaluated by
:func:`asm_envs.evaluation.evaluate` through a picklable policy factory.

Modules
-------
registry      the methods (``METHODS``, :func:`get_method`, :func:`register_method`): one
              row each, with its hyperparameters and its budget in every preset
config        the presets, and the hyperparameters with ``hyperparams.yml`` (RL Zoo format)
              as their override file
common        run context, env construction, learning-curve evaluation, checkpoints
pi2           PI-BB and per-time-step PI2 updates, relative-entropy temperature
episodic      CMA-ES and PI-BB per tilt on the episodic env; the kernel-weights policy
scratch       SB3 PPO / SAC from scratch
pmnn          the demo PMNN bundle (built and cached), its torch twin, the warm-start copy
ppo_pmnn      PPO fine-tuning of the PMNN as an SB3 ``ActorCriticPolicy``
residual_sac  residual SAC on the PMNN
retrain_loop  the authors' PI2 + retraining loop (Sutanto et al., arXiv 2007.00450)
stats         normalised scores, rliable statistics, the headline table, figures
benchmark     presets x methods x seeds as resumable run units
benchmark_run the whole benchmark of a preset (``asm-envs rl benchmark``): demo PMNN,
              units, statistics, table, figures, results.json
single_run    one run of a method (``asm-envs rl train``): train or reload, evaluate,
              result.json and curve.png
distillation_study  the PI2 + retraining loop under each distillation option
              (``asm-envs distillation``)
parallel_bench  the execution layer's scaling, measured and projected
              (``asm-envs bench parallel``)

See ``docs/baselines.md``.
"""

__all__: list[str] = []
