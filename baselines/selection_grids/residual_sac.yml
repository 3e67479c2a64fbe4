# Issue 33, items 1 and 3: residual SAC on the PMNN, chosen on the validation tilts (11
# and -4 deg) by `asm-envs rl select`, with the standard preset's 100-episode budget (2 of
# them the replay-buffer prefill). Written before any candidate ran. The row's prefill is
# residual 0, one action per state, and its actor learns from the first gradient step:
# the critic's slope in the action, which the actor follows, is then an extrapolation.
# The fix freezes the actor for its first 5 episodes (4925 env steps) while the critics
# learn, and prefills with the initial policy's noise; alpha 0.1 halves the residual's
# reach (the PMNN's coupling at these tilts is 0.07-0.36 action units on average over a
# primitive, at most 0.51; alpha 0.2 lets the residual add up to 0.2), with the same
# initial noise on the combined action.
method: residual_sac
# the row's values of the knobs this grid varies, when it was written
base:
  ent_coef: auto                 # SB3's default, learned from an initial 1.0
  method: {alpha: 0.2, critic_warmup_steps: 0, prefill_noise: false}
candidates:
  row: {}
  warmup_noise:
    method: {critic_warmup_steps: 4925, prefill_noise: true}
  warmup_noise_alpha01:
    method: {critic_warmup_steps: 4925, prefill_noise: true, alpha: 0.1}
  # Round 2, written after the row had run and before any other candidate finished: the
  # row's logs show SB3's entropy coefficient starting at 1.0 and falling by about a third
  # per episode (0.67, 0.45, 0.30, ... 1e-4), while the per-step reward is 0.007-0.009:
  # for its first episodes the actor maximises entropy, not reward (actor loss -9 to -15,
  # the entropy term), and at 11 deg (seed 0) the misalignment went 2.42, 2.32, 2.80,
  # 3.38 deg at 0, 20, 40 and 60 episodes. An
  # initial coefficient of the reward's size (SB3: the coefficient is the inverse of the
  # SAC paper's reward scale) tests that cause alone.
  ent001:
    ent_coef: auto_0.01
