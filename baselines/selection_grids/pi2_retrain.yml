# Issue 33, item 1-2: the PI2 + retraining loop's settings, chosen on the validation tilts
# (11 and -4 deg) by `asm-envs rl select`, with the standard preset's 100-episode budget.
# Written before any candidate ran, from the budget: the row spends 81 episodes on one
# PI2 update of 38 samples; the others fit several updates of fewer samples, with and
# without PoWER's reuse of the best earlier samples, distilled at the end (one
# iteration) or after each of three iterations, and vary the stage and the exploration.
# Episode counts per run are in the comments (closed loop + open loop + samples x updates
# + improved + retrained).
method: pi2_retrain
# the row and the standard preset's knobs when this grid was written
base:
  method: {preset: authors_more_improved, stages: [[2, 3]]}
candidates:
  row: {}                                  # 8 + 3 + 38 + 24 + 8 = 81
  updates5:                                # 8 + 0 + 12 x 5 + 24 + 0 = 92
    method: {open_loop_rollouts: 0, samples: 12, updates: 5, retrained_rollouts: 0}
  updates5_reuse:                          # as updates5, each update also weighs the 12 best earlier samples
    method: {open_loop_rollouts: 0, samples: 12, updates: 5, reuse_samples: 12,
             retrained_rollouts: 0}
  updates8_reuse:                          # 6 + 0 + 8 x 8 + 24 + 0 = 94
    method: {closed_loop_rollouts: 6, open_loop_rollouts: 0, samples: 8, updates: 8,
             reuse_samples: 8, retrained_rollouts: 0}
  iterations3_reuse:                       # (4 + 0 + 10 x 2 + 8 + 4) + 2 x (0 + 0 + 20 + 8 + 4) = 100
    method: {closed_loop_rollouts: 4, open_loop_rollouts: 0, samples: 10, updates: 2,
             reuse_samples: 10, improved_rollouts: 8, retrained_rollouts: 4,
             reuse_closed_loop: true, accumulate: true}
  updates5_reuse_p3:                       # updates5_reuse on primitive 3 alone (the scored one)
    method: {open_loop_rollouts: 0, samples: 12, updates: 5, reuse_samples: 12,
             retrained_rollouts: 0, stages: [[3]]}
  updates5_reuse_sigma02:                  # updates5_reuse with twice the initial exploration
    method: {open_loop_rollouts: 0, samples: 12, updates: 5, reuse_samples: 12,
             retrained_rollouts: 0, sigma: 0.2}
  # Round 2, written after round 1 had run (its table: docs/records/rl_selection/):
  # twice the initial exploration did most, so it is crossed with the other structure
  # choices (no reuse, 8 updates), raised once more (0.3; the kernel weights live in
  # [-1, 1]; the cmaes and pi2 rows start at 0.2), and tried with the distillation
  # option of issue 22 (the new setting weighted to half the training rows).
  updates5_sigma02:
    method: {open_loop_rollouts: 0, samples: 12, updates: 5, retrained_rollouts: 0,
             sigma: 0.2}
  updates8_reuse_sigma02:
    method: {closed_loop_rollouts: 6, open_loop_rollouts: 0, samples: 8, updates: 8,
             reuse_samples: 8, retrained_rollouts: 0, sigma: 0.2}
  updates5_reuse_sigma03:
    method: {open_loop_rollouts: 0, samples: 12, updates: 5, reuse_samples: 12,
             retrained_rollouts: 0, sigma: 0.3}
  updates5_reuse_sigma02_share05:
    method: {open_loop_rollouts: 0, samples: 12, updates: 5, reuse_samples: 12,
             retrained_rollouts: 0, sigma: 0.2, new_share: 0.5}
