"""Chapter 5's DQN against Stable-Baselines3 (printed, not asserted; seeded).

    python benchmarks/bench_dqn.py [--steps 50000] [--seeds 5]

DQN on CartPole-v1: the reference (``solutions.dqn.train_dqn``, one torch thread) for
``--steps`` environment steps on each seed, then the greedy policy's mean return over 20
evaluation episodes and the CPU seconds of the run; the same seeds trained side by side in one
batched run (``solutions.dqn_figures.train_dqn_batched``, as the book page trains them), with its
CPU seconds per seed; beside them Stable-Baselines3's DQN with the rl-baselines3-zoo
hyperparameters for CartPole-v1 on the same seeds and budget, and the CPU ratios of both of ours
to SB3. Stable-Baselines3 is not part of the course environment; create a separate one for it:

    python3.11 -m venv .venv-bench
    .venv-bench/bin/pip install -r requirements.lock -r benchmarks/requirements-baselines.txt
    .venv-bench/bin/python benchmarks/bench_dqn.py

Run with the course's .venv, the SB3 column says that it needs that environment. (Figure 9.1's
speed is measured by ``benchmarks/bench_fa.py``.)

Times are CPU seconds of this process (``time.process_time``); several CPU-bound jobs on the same
cores inflate them too, so run it alone.
"""
import argparse
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import rlcourse  # noqa: E402,F401  (registers the environments)
from solutions import dqn, dqn_figures  # noqa: E402

torch.set_num_threads(1)

# Ours: one gradient step every 2 environment steps, the target copied every 250, Adam at 1e-3,
# epsilon down to its floor in the first tenth of the run. Chosen on seeds 10-19 (10 seeds x 5e4
# steps per setting, batched), never on the benchmark's seeds: 9 of 10 reached 475, against 6 of
# 10 with lr 2.3e-3 and epsilon decaying over 16% of the run (lr 1e-3 alone: 6 of 10; the shorter
# decay alone: 6 of 10). Seeds 20-29, run afterwards: 7 of 10 against 8 of 10, so over 20 seeds
# 16 against 14, and a mean return of 453 against 372 (the lower rate collapses less often).
# With Adam's fused kernel (solutions.dqn.new_optimizer; the same update, rounded differently, so
# each seed takes another path), seeds 10-29 reached 475 on 17 of 20 batched and 19 of 20 one seed
# per run: about 85% per seed, so 4 of 5 seeds is likely (about 0.84), not certain.
OURS = dict(hidden=(128, 128), learning_rate=1e-3, buffer_size=50_000, batch_size=64, learning_starts=1_000,
            train_every=2, target_every=250, epsilon_end=0.04, gamma=0.99)
EPSILON_DECAY_FRACTION = 0.1  # of the run's steps
# rl-baselines3-zoo, hyperparams/dqn.yml, CartPole-v1.
ZOO = dict(learning_rate=2.3e-3, batch_size=64, buffer_size=100_000, learning_starts=1_000, gamma=0.99,
           target_update_interval=10, train_freq=256, gradient_steps=128, exploration_fraction=0.16,
           exploration_final_eps=0.04, policy_kwargs=dict(net_arch=[256, 256]))


def evaluate(act, seed, episodes=20):
    """Mean undiscounted return of ``act(observation) -> action`` over ``episodes`` episodes."""
    env, returns = gym.make("CartPole-v1"), []
    for i in range(episodes):
        observation, _ = env.reset(seed=seed + 10_000 if i == 0 else None)
        total, done = 0.0, False
        while not done:
            observation, reward, terminated, truncated, _ = env.step(act(observation))
            total += reward
            done = terminated or truncated
        returns.append(total)
    return float(np.mean(returns))


def _config(steps):
    return dqn.DQNConfig(**OURS, total_steps=steps, epsilon_decay_steps=int(EPSILON_DECAY_FRACTION * steps), eval_every=steps + 1)


def ours(seed, steps):
    """(evaluation return, CPU seconds) of ``dqn.train_dqn`` on one seed."""
    start = time.process_time()
    run = dqn.train_dqn(_config(steps), seed)
    cpu = time.process_time() - start
    return evaluate(lambda o: dqn.greedy_action(run.q_net, o), seed), cpu


def ours_batched(seeds, steps):
    """[(evaluation return, CPU seconds / len(seeds))] of one ``train_dqn_batched`` run over
    ``seeds``: the same algorithm seed by seed (tested in float64; in float32 the batched
    products round differently, so a long run can take another path than the single-seed one)."""
    start = time.process_time()
    runs = dqn_figures.train_dqn_batched(_config(steps), seeds)
    cpu = (time.process_time() - start) / len(seeds)
    return [(evaluate(lambda o, net=run.q_net: dqn.greedy_action(net, o), seed), cpu)
            for seed, run in zip(seeds, runs)]


def sb3(seed, steps):
    try:
        from stable_baselines3 import DQN
    except ImportError:
        return None
    model = DQN("MlpPolicy", gym.make("CartPole-v1"), seed=seed, device="cpu", verbose=0, **ZOO)
    start = time.process_time()
    model.learn(total_timesteps=steps)
    cpu = time.process_time() - start
    return evaluate(lambda o: int(model.predict(o, deterministic=True)[0]), seed), cpu


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=50_000)
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args(argv)

    print(f"DQN on CartPole-v1, {args.steps} env steps, greedy return over 20 episodes, one torch thread")
    print("ours: one seed per run (train_dqn) and all seeds in one batched run (train_dqn_batched, "
          "CPU seconds per seed); the ratios are each one's CPU over SB3's")
    print(f"{'seed':>4} {'ours':>6} {'CPU s':>6} {'batched':>7} {'CPU s':>6} {'SB3':>6} {'CPU s':>6} "
          f"{'ratio':>6} {'ratio batched':>13}")
    seeds = list(range(args.seeds))
    batched = ours_batched(seeds, args.steps)
    solved, solved_batched, ratios, ratios_batched = 0, 0, [], []
    for seed, (batched_return, batched_cpu) in zip(seeds, batched):
        ours_return, ours_cpu = ours(seed, args.steps)
        solved += ours_return >= 475
        solved_batched += batched_return >= 475
        row = f"{seed:>4} {ours_return:>6.1f} {ours_cpu:>6.1f} {batched_return:>7.1f} {batched_cpu:>6.1f}"
        baseline = sb3(seed, args.steps)
        if baseline is None:
            print(f"{row} {'SB3 needs .venv-bench (see docstring)':>40}")
            continue
        ratios.append(ours_cpu / baseline[1])
        ratios_batched.append(batched_cpu / baseline[1])
        print(f"{row} {baseline[0]:>6.1f} {baseline[1]:>6.1f} {ratios[-1]:>6.2f} {ratios_batched[-1]:>13.2f}")
    print(f"a return of 475 or more: ours on {solved}, batched on {solved_batched} of {args.seeds} seeds "
          "(target: 4 of 5)")
    if ratios:
        print(f"CPU ratio to SB3, per seed at most (target: 0.5): ours {max(ratios):.2f}, "
              f"batched {max(ratios_batched):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
