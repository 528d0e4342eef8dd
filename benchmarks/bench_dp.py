"""Value iteration on a large random MDP: the vectorised reference against a per-state loop.

    python benchmarks/bench_dp.py [--states 10000] [--actions 10] [--successors 50]

Prints (asserts nothing): the time of value iteration to theta = 1e-8 with ``solutions.dp``
on a seeded random MDP in the sparse layout (K successors per state-action pair), the time of
a per-state Python loop doing the same sweeps (run for a few sweeps and extrapolated) and of
plain Python loops over states, actions and successors (run on a subset of states and
extrapolated), their ratios, one reference sweep against one sparse matrix-vector product with the same number of
non-zeros (the lower bound of a sweep), and the peak memory. Wall-clock times on a shared
machine are noisy: each is the best of several repeats.
"""
import argparse
import resource
import time
import tracemalloc
import warnings

import numpy as np

from rlcourse.envs.tabular import random_sparse_mdp
from solutions import dp

GAMMA, THETA, SEED = 0.9, 1e-8, 0


def loop_sweep(mdp, v):
    """One value-iteration sweep written state by state, as the pseudo-code reads."""
    next_states, probs = mdp.P.next_states, mdp.P.probs
    v_new = np.empty_like(v)
    for s in range(mdp.n_states):
        q_s = mdp.R[s] + mdp.gamma * np.sum(probs[s] * v[next_states[s]], axis=1)
        v_new[s] = q_s.max()
    return v_new


def pure_python_sweep_time(mdp, v, n_states):
    """Seconds for a sweep of plain Python loops over s, a and successors, on ``n_states`` states."""
    next_states, probs = mdp.P.next_states.tolist(), mdp.P.probs.tolist()
    R, gamma, values = mdp.R.tolist(), mdp.gamma, v.tolist()
    start = time.perf_counter()
    for s in range(n_states):
        best = -float("inf")
        for a in range(mdp.n_actions):
            expected = sum(p * values[t] for p, t in zip(probs[s][a], next_states[s][a]))
            best = max(best, R[s][a] + gamma * expected)
    return time.perf_counter() - start


def csr_of(mdp):
    """The (S*A) x S transition matrix in CSR form: (data, indices, row starts)."""
    n_rows = mdp.n_states * mdp.n_actions
    k = mdp.P.probs.shape[-1]
    return mdp.P.probs.reshape(-1), mdp.P.next_states.reshape(-1), np.arange(n_rows) * k


def numpy_csr_matvec(data, indices, row_starts, v):
    return np.add.reduceat(data * v[indices], row_starts)


def torch_csr_matvec_timer(mdp, v, repeats):
    """Best time of torch's compiled CSR matrix-vector product on one thread, or None."""
    try:
        import torch
    except ImportError:
        return None
    torch.set_num_threads(1)
    n_rows, k = mdp.n_states * mdp.n_actions, mdp.P.probs.shape[-1]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "sparse CSR support is in beta"
        matrix = torch.sparse_csr_tensor(torch.arange(0, n_rows * k + 1, k),
                                         torch.tensor(mdp.P.next_states.reshape(-1)),
                                         torch.tensor(mdp.P.probs.reshape(-1)),
                                         size=(n_rows, mdp.n_states))
    vector = torch.from_numpy(v)
    return dp.best_time(lambda: matrix @ vector, repeats)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=10_000)
    parser.add_argument("--actions", type=int, default=10)
    parser.add_argument("--successors", type=int, default=50)
    parser.add_argument("--loop-sweeps", type=int, default=3, help="sweeps the loop baseline runs")
    parser.add_argument("--pure-python-states", type=int, default=500,
                        help="states the plain-Python baseline sweeps before extrapolating")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)

    rng = np.random.default_rng(SEED)
    mdp = random_sparse_mdp(args.states, args.actions, args.successors, GAMMA, rng)
    nnz = mdp.P.probs.size
    print(f"random MDP: {args.states} states x {args.actions} actions x {args.successors} successors "
          f"({nnz:,} non-zeros, sparse layout), gamma = {GAMMA}, theta = {THETA}, seed {SEED}")

    v_star, _, n_sweeps = dp.value_iteration(mdp, theta=THETA)
    t_reference = dp.best_time(lambda: dp.value_iteration(mdp, theta=THETA), args.repeats)
    print(f"reference value iteration: {n_sweeps} sweeps, {t_reference:.2f} s "
          f"({t_reference / n_sweeps * 1e3:.1f} ms per sweep, incl. policy extraction)")

    v = np.zeros(mdp.n_states)
    check = loop_sweep(mdp, v)
    assert np.allclose(check, dp.q_from_v(mdp, v).max(axis=1))
    t_loop_sweep = dp.best_time(lambda: loop_sweep(mdp, v_star), args.loop_sweeps)
    t_loop = t_loop_sweep * n_sweeps
    print(f"per-state Python loop: {t_loop_sweep * 1e3:.0f} ms per sweep (best of {args.loop_sweeps} "
          f"sweeps, extrapolated to {n_sweeps} sweeps: {t_loop:.1f} s)")
    print(f"speed-up of the reference over the loop: {t_loop / t_reference:.1f}x")
    subset = min(args.pure_python_states, mdp.n_states)
    t_pure = pure_python_sweep_time(mdp, v_star, subset) * mdp.n_states / subset * n_sweeps
    print(f"plain Python loops over s, a, s' (no numpy): timed on {subset} states, extrapolated to "
          f"{mdp.n_states} states x {n_sweeps} sweeps: {t_pure:.0f} s, {t_pure / t_reference:.0f}x the reference")

    t_sweep = dp.best_time(lambda: np.abs(dp.q_from_v(mdp, v_star).max(axis=1) - v_star).max(), 10)
    data, indices, row_starts = csr_of(mdp)
    t_numpy_csr = dp.best_time(lambda: numpy_csr_matvec(data, indices, row_starts, v_star), 10)
    t_torch_csr = torch_csr_matvec_timer(mdp, v_star, 10)
    print(f"one reference sweep (backup, max, change): {t_sweep * 1e3:.1f} ms")
    print(f"one sparse matrix-vector product, {nnz:,} non-zeros (no scipy here):")
    print(f"  numpy CSR (gather, multiply, reduceat): {t_numpy_csr * 1e3:.1f} ms "
          f"-> sweep / product = {t_sweep / t_numpy_csr:.2f}")
    if t_torch_csr is not None:
        print(f"  torch CSR, 1 thread:                    {t_torch_csr * 1e3:.1f} ms "
              f"-> sweep / product = {t_sweep / t_torch_csr:.2f}")

    tracemalloc.start()
    dp.value_iteration(mdp, theta=THETA)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    dense_gb = args.states * args.actions * args.states * 8 / 1e9
    print(f"peak memory allocated during value iteration: {peak / 1e6:.0f} MB "
          f"(the layout itself: {(mdp.P.probs.nbytes + mdp.P.next_states.nbytes) / 1e6:.0f} MB; "
          f"a dense S x A x S array would need {dense_gb:.0f} GB)")
    print(f"peak resident size of this process: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3:.0f} MB")
    print("(wall-clock times on a shared 2-core machine: expect noise of 10-30%)")


if __name__ == "__main__":
    main()
