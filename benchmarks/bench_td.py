"""Chapter 4 speed figures (printed, not asserted; seeded). Times are wall-clock and noisy on a
shared machine.

    python benchmarks/bench_td.py [--loop-runs N]

1. Figure 6.5 (10,000 runs x 300 episodes x 2 methods) vectorised across runs, against a per-run
   loop through the gymnasium API, timed on ``--loop-runs`` runs and extrapolated.
2. Example 6.2's RMS curves (100 runs x 100 episodes, 7 step sizes) the same way.
3. Tabular Q-learning on CliffWalking-v1: steps per second through the gymnasium API, against
   the same number of bare ``env.step`` calls with pre-drawn random actions.
"""
import argparse
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import rlcourse  # noqa: E402,F401  (registers the environments)
from solutions import mc_td, td_control  # noqa: E402
from solutions.intro import run_episode, uniform_random_policy  # noqa: E402

TD_ALPHAS, MC_ALPHAS = (0.05, 0.1, 0.15), (0.01, 0.02, 0.03, 0.04)


def timed(function, *args):
    start = time.perf_counter()
    result = function(*args)
    return time.perf_counter() - start, result


def max_bias_loop(n_runs, rng):
    """The per-run baseline: each run its own learner through ``gym.make`` and ``step``."""
    env = gym.make("rlcourse/MaxBias-v0")
    for learner in (td_control.q_learning, td_control.double_q_learning):
        for run in range(n_runs):
            learner(env, 300, 0.1, 0.1, 1.0, rng, seed=run)


def max_bias_vectorised(rng):
    for method in ("q_learning", "double_q"):
        td_control.max_bias_left_fraction(method, 10_000, 300, rng)


def random_walk_loop(n_runs, rng):
    """Per-run baseline for Example 6.2: TD(0) and every-visit constant-alpha MC per run."""
    env, policy = gym.make("rlcourse/RandomWalk-v0"), uniform_random_policy(2)
    initial = np.r_[0.0, np.full(5, 0.5), 0.0]
    true_values = env.unwrapped.true_values()
    for alpha in TD_ALPHAS:
        for _ in range(n_runs):
            mc_td.rms_error(mc_td.td0_prediction(env, policy, initial, 100, alpha, 1.0, rng), true_values)
    for alpha in MC_ALPHAS:
        for _ in range(n_runs):
            episodes = [run_episode(env, policy, rng) for _ in range(100)]
            mc_td.rms_error(mc_td.mc_prediction(episodes, initial, 1.0, alpha, first_visit=False),
                            true_values)


def random_walk_vectorised(rng):
    mc_td.random_walk_rms("td", TD_ALPHAS, 100, 100, rng)
    mc_td.random_walk_rms("mc", MC_ALPHAS, 100, 100, rng)


def bare_steps(n_steps, rng):
    env = gym.make("CliffWalking-v1")
    env.reset(seed=0)
    actions = rng.integers(4, size=n_steps).tolist()
    start = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return time.perf_counter() - start


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--loop-runs", type=int, default=100,
                        help="runs of the per-run loops actually timed (then extrapolated)")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(0)
    print("Chapter 4 benchmarks (wall clock; the machine is shared, so expect noise)\n")

    vector_time, _ = timed(max_bias_vectorised, rng)
    loop_time, _ = timed(max_bias_loop, args.loop_runs, rng)
    loop_full = loop_time * 10_000 / args.loop_runs
    print("Figure 6.5, 10,000 runs x 300 episodes x 2 methods")
    print(f"  vectorised across runs: {vector_time:8.2f} s")
    print(f"  per-run loop:           {loop_full:8.2f} s  (timed on {args.loop_runs} runs: "
          f"{loop_time:.2f} s, extrapolated x{10_000 / args.loop_runs:g})")
    print(f"  ratio: {loop_full / vector_time:.0f}x  (target >= 50x)\n")

    vector_time, _ = timed(random_walk_vectorised, rng)
    loop_runs = min(args.loop_runs, 100)
    loop_time, _ = timed(random_walk_loop, loop_runs, rng)
    loop_full = loop_time * 100 / loop_runs
    print("Example 6.2 RMS curves, 7 step sizes x 100 runs x 100 episodes")
    print(f"  vectorised across runs: {vector_time:8.2f} s")
    print(f"  per-run loop:           {loop_full:8.2f} s  (timed on {loop_runs} runs per step size"
          + ("" if loop_runs == 100 else f", extrapolated x{100 / loop_runs:g}") + ")")
    print(f"  ratio: {loop_full / vector_time:.0f}x  (target >= 50x)\n")

    env = gym.make("CliffWalking-v1")
    learn_time, run = timed(td_control.q_learning, env, 500, 0.5, 0.1, 1.0, rng)
    n_steps = int(run.lengths.sum())
    env_time = bare_steps(n_steps, rng)
    print(f"Q-learning on CliffWalking-v1 (500 episodes, {n_steps} steps, gymnasium API)")
    print(f"  learner:         {n_steps / learn_time:10.0f} steps/s  ({learn_time * 1e6 / n_steps:.1f} us a step)")
    print(f"  bare env.step:   {n_steps / env_time:10.0f} steps/s  ({env_time * 1e6 / n_steps:.1f} us a step)")
    print(f"  learner / bare:  {learn_time / env_time:.2f}x the time; the learner adds "
          f"{(learn_time - env_time) / env_time:.2f}x on top of the environment (target <= 2x)")


if __name__ == "__main__":
    main()
