# Hyperparameter overrides of the methods of `baselines`, in RL Zoo's format: one top-level
# key per method (RL Zoo keys by env id; here one env can carry several methods, so the key
# is the method), with RL Zoo's fields (env_id, n_timesteps, policy, policy_kwargs as a
# mapping, and the algorithm's own constructor kwargs); fields that are not SB3 constructor
# kwargs go under `method:` (read by the method's module).
#
# Every method's own hyperparameters are in its row in baselines/registry.py. An entry here
# (or in a file passed as `--hyperparams FILE` to `asm-envs rl train` and
# `asm-envs rl benchmark`) is merged over them: `method` and `policy_kwargs` key by key,
# every other field replaced. `n_timesteps` is the budget when no benchmark preset gives
# one (`asm-envs rl train` without --episodes). This file overrides nothing; for example
#
#   cmaes:
#     method:
#       popsize: 4
#   ppo:
#     learning_rate: 1.0e-4
#     policy_kwargs: {net_arch: [128, 128]}
