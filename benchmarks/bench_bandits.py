"""Time Sutton & Barto's Fig 2.2 (3 epsilons x 2000 runs x 1000 steps) two ways.

    python benchmarks/bench_bandits.py [--baseline-runs N]

The reference code (``solutions.bandit_figures.figure_2_2``) runs all 2000 runs of one epsilon
as arrays; the baseline below is the plain per-run Python loop of the book's companion code.
Both print the Fig 2.2 statistics (last 100 of 1000 steps), which must agree within their
sampling error. With ``--baseline-runs N`` < 2000 the baseline runs N runs per epsilon and
its time is scaled up to 2000 (said so in the output).
"""
import argparse
import time

import numpy as np

from solutions.bandit_figures import figure_2_2

EPSILONS = (0.0, 0.01, 0.1)
RUNS, STEPS, K = 2000, 1000, 10


def per_run_loop(epsilon, n_runs, rng):
    """The baseline: one run at a time, one step at a time, scalars only."""
    rewards = np.zeros((n_runs, STEPS))
    optimal = np.zeros((n_runs, STEPS))
    for run in range(n_runs):
        q_star = rng.normal(size=K)
        best = np.argmax(q_star)
        estimates, counts = np.zeros(K), np.zeros(K)
        for t in range(STEPS):
            if rng.random() < epsilon:
                action = rng.integers(K)
            else:
                action = rng.choice(np.flatnonzero(estimates == estimates.max()))
            reward = rng.normal(q_star[action], 1.0)
            counts[action] += 1
            estimates[action] += (reward - estimates[action]) / counts[action]
            rewards[run, t] = reward
            optimal[run, t] = action == best
    return rewards.mean(axis=0), optimal.mean(axis=0)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline-runs", type=int, default=RUNS)
    args = parser.parse_args()

    figure_2_2(seed=1, n_runs=50, n_steps=50)  # warm-up: imports and first calls
    start = time.perf_counter()
    reference = figure_2_2(seed=0, n_runs=RUNS, n_steps=STEPS, epsilons=EPSILONS)
    reference_seconds = time.perf_counter() - start

    rng = np.random.default_rng(0)
    start = time.perf_counter()
    baseline = {eps: per_run_loop(eps, args.baseline_runs, rng) for eps in EPSILONS}
    baseline_seconds = (time.perf_counter() - start) * RUNS / args.baseline_runs
    scaled = "" if args.baseline_runs == RUNS else f" (ran {args.baseline_runs} runs per epsilon, scaled to {RUNS})"

    print(f"Fig 2.2: {len(EPSILONS)} epsilons x {RUNS} runs x {STEPS} steps")
    print(f"  reference (vectorised across runs): {reference_seconds:7.2f} s")
    print(f"  baseline (per-run Python loop):     {baseline_seconds:7.2f} s{scaled}")
    print(f"  speed-up:                           {baseline_seconds / reference_seconds:7.1f} x")
    print("  last 100 steps     reference          baseline")
    for eps in EPSILONS:
        ref, (base_reward, base_optimal) = reference[eps], baseline[eps]
        print(f"  eps={eps:<5}  reward {ref.mean_reward[-100:].mean():.3f}  optimal {ref.optimal_fraction[-100:].mean():.1%}"
              f"   reward {base_reward[-100:].mean():.3f}  optimal {base_optimal[-100:].mean():.1%}")


if __name__ == "__main__":
    main()
