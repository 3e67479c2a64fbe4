"""The env's steps/s, its overhead over raw physics, Pusher-v5, vector envs, resets, SB3.

Measures, in one run:

* env_steps_per_s: TiltBoardScraping-v2 steps per second over whole episodes at 5 deg,
  median over --episodes timed episodes (the oracle's actions of a recording episode are
  replayed, so no policy time is counted).
* overhead_ratio: env time / raw mujoco.mj_step time for the same physics substeps
  (3 control steps x n_substeps per env step) over a whole episode, median over the
  episodes. The raw replay starts each block of --block-steps env steps from the MjData
  snapshot of a recording episode and applies the PD targets (ctrl) that the env
  computed there: same model, substeps, trajectory and contacts. The env is
  deterministic, so the timed episodes retrace the recording bit for bit. Env, simulator
  and raw blocks alternate, so load changes on a shared machine hit all three alike.
  overhead_ratio_block_median is the median of the per-block ratios; it is higher,
  because most blocks are cheap in-air or light-contact physics, where the fixed Python
  cost weighs more.
* sim_only_overhead_ratio: the same for the simulator facade alone (3 x ScrapingSim.step
  with the poses the env commanded), which shows how much of the overhead is the env's
  (DMP integration, observation, reward, info) and how much the simulator's
  (controllers, tactile model, paint, metrics).
* pusher_v5_steps_per_s: Gymnasium's Pusher-v5 with random actions, median over blocks,
  in the same process.
* policies: the reference nominal and oracle policies at --policy-roll-deg (10 deg): mean
  |roll misalignment| over primitive 3, paint removed, return, success rate.
* async_vec_steps_per_s: env steps per second (all envs counted) of
  gym.make_vec(id, n, vectorization_mode="async") at 1 and 2 workers, and their ratio
  async_vec_scaling (target >= 1.7 on 2 cores); async_vec2_steps_per_s is the 2-worker
  rate.
* prim3_resets: TiltBoardScrapingPrim3-v2 resets per second (the lead-in: primitives 1
  and 2) with the cached free-air prefix (fast_lead_in=True, the default) and without
  it, alternating, in one process; and the steps per second of whole Prim3 episodes
  counting their resets.
* episodic_episodes_per_s: TiltBoardScrapingEpisodic-v2 episodes (one reset and one
  step, the whole skill) per second with random weights.
* rl_probe (--rl-steps, 0 skips it; needs the rl extra otherwise): SB3 PPO (MlpPolicy,
  n_steps=1024) and SAC training steps per second on TiltBoardScrapingPrim3-v2 and on
  Gymnasium's Pendulum-v1, the same [64, 64] network, torch.set_num_threads(1), side by
  side in one process; ratio = Pendulum's rate / ours (target for PPO <= 1.5).
  baselines.speed.speed_probe measures the same pair with n_steps=256; this probe keeps
  the issue's n_steps=1024.

Writes DIR/results.json atomically and prints a table.

Example:
  asm-envs bench env --out runs/bench/env
  asm-envs bench env --out runs/bench/env --rl-steps 0    # without SB3 (no rl extra)
"""

from __future__ import annotations

import argparse
import functools
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``asm-envs bench env``."""
    parser.add_argument("--out", required=True, type=Path, help="output directory")
    parser.add_argument("--episodes", type=int, default=5,
                        help="timed env episodes (default 5)")
    parser.add_argument("--block-steps", type=int, default=50, help="env steps per block")
    parser.add_argument("--pusher-blocks", type=int, default=20,
                        help="Pusher-v5 timing blocks")
    parser.add_argument("--vec-steps", type=int, default=500, help="async vector env steps")
    parser.add_argument("--resets", type=int, default=8,
                        help="timed Prim3 resets per lead-in mode (default 8)")
    parser.add_argument("--episodic-episodes", type=int, default=3,
                        help="timed Episodic-v2 episodes (default 3)")
    parser.add_argument("--rl-steps", type=int, default=2048,
                        help="PPO training steps per env in the RL probe; 0 skips the probe")
    parser.add_argument("--sac-steps", type=int, default=600,
                        help="SAC training steps per env in the RL probe; 0 skips SAC")
    parser.add_argument("--roll-deg", type=float, default=5.0, help="board roll [deg]")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--policy-roll-deg", type=float, default=10.0,
                        help="board roll of the nominal-vs-oracle comparison [deg]")
    parser.add_argument("--policy-episodes", type=int, default=3,
                        help="episodes per policy in the comparison (seeds 0..n-1)")


def needed_extras(args: argparse.Namespace) -> tuple[str, ...]:
    """The rl extra (SB3, torch) when the RL probe runs (``--rl-steps`` > 0)."""
    return ("rl",) if args.rl_steps > 0 else ()


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Run every timing (and the RL probe), write the results, print the tables."""
    for name in ("episodes", "block_steps", "pusher_blocks", "vec_steps", "policy_episodes",
                 "resets", "episodic_episodes"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be >= 1")
    for name in ("rl_steps", "sac_steps"):
        if getattr(args, name) < 0:
            parser.error(f"--{name.replace('_', '-')} must be >= 0")
    from asm_envs.studies.env_bench import bench_env, format_env_tables

    probe = None
    if args.rl_steps > 0:
        from baselines.env_speed import rl_probe

        probe = functools.partial(rl_probe, args.rl_steps, args.sac_steps, args.seed)
    results = bench_env(args.out, episodes=args.episodes, block_steps=args.block_steps,
                        pusher_blocks=args.pusher_blocks, vec_steps=args.vec_steps,
                        resets=args.resets, episodic_episodes=args.episodic_episodes,
                        roll_deg=args.roll_deg, seed=args.seed,
                        policy_roll_deg=args.policy_roll_deg,
                        policy_episodes=args.policy_episodes, rl_probe=probe)
    print(format_env_tables(results))
    print(f"wrote {args.out / 'results.json'}")
    return 0
