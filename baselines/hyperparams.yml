# Hyperparameters of every method of `baselines`, in RL Zoo's format: one top-level key per
# method (RL Zoo keys by env id; here one env can carry several methods, so the key is the
# method and `env_id` names the env), with RL Zoo's fields (n_timesteps, policy,
# policy_kwargs as a mapping, and the algorithm's own constructor kwargs). Fields that are
# not SB3 constructor kwargs are listed under `method:` (read by the method's module).
# `n_timesteps` is the budget when no benchmark preset overrides it (scripts/train_rl.py
# without --episodes). Nothing here was tuned on an RL outcome: the SB3 entries are SB3's
# and RL Zoo's usual defaults for small continuous-control tasks, scaled to our horizon.

ppo:
  env_id: asm_envs/TiltBoardScraping-v0
  n_timesteps: 200000
  policy: MlpPolicy
  n_steps: 1024
  batch_size: 64
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}

sac:
  env_id: asm_envs/TiltBoardScraping-v0
  n_timesteps: 50000
  policy: MlpPolicy
  learning_rate: 3.0e-4
  buffer_size: 100000
  learning_starts: 200
  batch_size: 128
  train_freq: 1
  gradient_steps: 1
  gamma: 0.99
  tau: 0.005
  policy_kwargs: {net_arch: [64, 64]}

ppo_prim3:
  env_id: asm_envs/TiltBoardScrapingPrim3-v0
  n_timesteps: 100000
  policy: MlpPolicy
  n_steps: 512
  batch_size: 64
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}

sac_prim3:
  env_id: asm_envs/TiltBoardScrapingPrim3-v0
  n_timesteps: 30000
  policy: MlpPolicy
  learning_rate: 3.0e-4
  buffer_size: 100000
  learning_starts: 200
  batch_size: 128
  train_freq: 1
  gradient_steps: 1
  gamma: 0.99
  tau: 0.005
  policy_kwargs: {net_arch: [64, 64]}

cmaes:
  env_id: asm_envs/TiltBoardScrapingEpisodic-v0
  n_timesteps: 200          # env episodes (one step = one episode) per tilt
  method:
    sigma0: 0.2             # initial step size [action units]
    popsize: 8

pi2:
  env_id: asm_envs/TiltBoardScrapingEpisodic-v0
  n_timesteps: 200          # env episodes per tilt
  method:
    samples: 8              # rollouts per update
    sigma: 0.2              # exploration std [action units]
    sigma_decay: 0.9        # per update
    kl_bound: 1.0           # relative-entropy bound of the temperature [nats]

pmnn:
  env_id: asm_envs/TiltBoardScraping-v0
  n_timesteps: 0            # the demo-trained reference: no env episodes

ppo_pmnn:
  env_id: asm_envs/TiltBoardScraping-v0
  n_timesteps: 100000
  policy: PMNNActorCriticPolicy
  n_steps: 985              # one episode per rollout
  batch_size: 197
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 1.0e-4
  clip_range: 0.1
  target_kl: 0.01
  ent_coef: 0.0
  policy_kwargs: {critic_arch: [64, 64], log_std_init: -3.0}
  method:
    critic_warmup_rollouts: 2   # rollouts with the actor frozen (the critic learns first)

residual_sac:
  env_id: asm_envs/TiltBoardScraping-v0
  n_timesteps: 50000
  policy: MlpPolicy
  learning_rate: 1.0e-4
  buffer_size: 100000
  learning_starts: 0
  batch_size: 128
  train_freq: 1
  gradient_steps: 1
  gamma: 0.99
  tau: 0.005
  policy_kwargs: {net_arch: [64, 64]}  # no log_std_init: SB3's SAC uses it only with gSDE
  method:
    alpha: 0.2              # residual scale [action units per unit residual]
    action_log_std_init: -3.0  # log std of the combined action's initial noise [log action
                               # units]: ppo_pmnn's log_std_init, so both start as quiet
    prefill_episodes: 2     # PMNN rollouts put in the replay buffer before training

pi2_retrain:
  env_id: asm_envs/TiltBoardScraping-v0
  n_timesteps: 300          # env episodes in all
  method:
    iterations: 4
    samples: 38             # PI2 rollouts per update (the authors' count)
    updates: 1              # PI2 updates per iteration
    sigma: 0.1              # exploration std of the roll forcing weights [action units]
    kl_bound: 1.0           # relative-entropy bound of the temperature [nats]
    improved_rollouts: 2    # rollouts of the improved DMP that enter the retraining
    rollout_repeat: 10      # times each improved rollout's rows are repeated
    retrain_steps: 500      # RMSProp steps of the retraining
    retrain_lr: 1.0e-3
