# Issue 33, items 1 and 3: PPO on the PMNN actor, chosen on the validation tilts (11 and
# -4 deg) by `asm-envs rl select`, with the standard preset's 100-episode budget (one
# 985-step episode per rollout). Written before any candidate ran: the row's learning
# rate and initial std, each moved alone, and a longer value-function warm-up (the
# critic learns from the first rollouts before the actor moves), alone and with the
# larger rate.
method: ppo_pmnn
# the row's values of the knobs this grid varies, when it was written
base:
  learning_rate: 1.0e-4
  policy_kwargs: {log_std_init: -3.0}
  method: {critic_warmup_rollouts: 2}
candidates:
  row: {}                                  # lr 1e-4, log_std_init -3, 2 warm-up rollouts
  lr3e-4:
    learning_rate: 3.0e-4
  lr1e-3:
    learning_rate: 1.0e-3
  std_e-2:                                 # initial std e^-2 = 0.14 action units
    policy_kwargs: {log_std_init: -2.0}
  warmup10:                                # 10 of the 100 rollouts train the critic only
    method: {critic_warmup_rollouts: 10}
  lr3e-4_warmup10:
    learning_rate: 3.0e-4
    method: {critic_warmup_rollouts: 10}
