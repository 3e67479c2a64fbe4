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
  method: {alpha: 0.2, critic_warmup_steps: 0, prefill_noise: false}
candidates:
  row: {}
  warmup_noise:
    method: {critic_warmup_steps: 4925, prefill_noise: true}
  warmup_noise_alpha01:
    method: {critic_warmup_steps: 4925, prefill_noise: true, alpha: 0.1}
