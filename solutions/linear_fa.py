"""Chapter 5, part 1: linear value-function approximation.

v(s, w) = w . x(s) with a feature vector x(s) of length d; a terminal state has x = 0, so
its value is 0 whatever w is. The pieces: state-aggregation features, the gradient Monte
Carlo and semi-gradient TD(0) updates, the exact TD fixed point w_TD = A^-1 b and the value
error VE(w) of a Markov chain given as arrays, and the expected semi-gradient DP sweep that
diverges on Baird's counterexample (with TDC, which does not).

Arrays of a Markov chain under a fixed policy: ``P`` of shape (S, S) between non-terminal
states (the missing mass of a row terminates), ``r`` of shape (S,) the expected reward of a
step, ``mu`` of shape (S,) the state weighting, ``X`` of shape (S, d) the features.
"""
import functools

import numpy as np


# --- Exercises -------------------------------------------------------------------------------

def aggregation_features(states, n_states, n_groups):
    """State-aggregation features: one-hot of the group of each state.

    The non-terminal states 1..n_states are split into ``n_groups`` groups of equal size
    (n_states / n_groups consecutive states each: states 1..n_states/n_groups form group 0);
    the terminal states 0 and n_states + 1 have the all-zero feature vector.

    Args:
        states: int array of shape (N,), values in 0..n_states + 1.
        n_states: int, divisible by n_groups.
        n_groups: int.

    Returns:
        float array of shape (N, n_groups).
    """
    states = np.asarray(states, dtype=np.int64)
    size = n_states // n_groups
    inside = (states >= 1) & (states <= n_states)
    x = np.zeros((len(states), n_groups))
    rows = np.flatnonzero(inside)
    x[rows, (states[rows] - 1) // size] = 1.0
    return x


def gradient_mc_update(w, x, target, alpha):
    """One gradient Monte Carlo step: w + alpha [G_t - v(S_t, w)] x(S_t).

    Args:
        w: weights, shape (d,).
        x: x(S_t), shape (d,).
        target: G_t, float.
        alpha: step size.

    Returns:
        the new weights, shape (d,) (w itself is left unchanged).
    """
    w, x = np.asarray(w, dtype=float), np.asarray(x, dtype=float)
    return w + alpha * (target - x @ w) * x


def semi_gradient_td0_update(w, x, reward, x_next, terminated, alpha, gamma):
    """One semi-gradient TD(0) step: w + alpha delta x(S), delta = R + gamma v(S', w) - v(S, w).

    The target R + gamma v(S', w) is treated as a constant (no gradient through v(S', w)); at a
    terminal S' it is R alone.

    Args:
        w: weights, shape (d,).
        x: x(S), shape (d,).
        reward: R, float.
        x_next: x(S'), shape (d,).
        terminated: bool, whether S' is terminal.
        alpha: step size.
        gamma: discount factor.

    Returns:
        the new weights, shape (d,) (w itself is left unchanged).
    """
    w, x, x_next = (np.asarray(a, dtype=float) for a in (w, x, x_next))
    bootstrap = 0.0 if terminated else gamma * (x_next @ w)
    delta = reward + bootstrap - x @ w
    return w + alpha * delta * x


def td_fixed_point(P, r, mu, X, gamma):
    """The TD fixed point w_TD = A^-1 b of linear semi-gradient TD(0) (Sutton & Barto eq. 9.12).

    A = X^T D (I - gamma P) X and b = X^T D r with D = diag(mu): the expected update
    E[w_{t+1} | w_t] = w_t + alpha (b - A w_t) is zero there.

    Args:
        P: (S, S), r: (S,), mu: (S,), X: (S, d) as in the module docstring.
        gamma: discount factor.

    Returns:
        w_TD, shape (d,).
    """
    P, r, mu, X = (np.asarray(a, dtype=float) for a in (P, r, mu, X))
    weighted = X.T * mu
    A = weighted @ (np.eye(len(mu)) - gamma * P) @ X
    b = weighted @ r
    return np.linalg.solve(A, b)


def value_error(w, X, v_pi, mu):
    """VE(w) = sum_s mu(s) [v_pi(s) - w . x(s)]^2 (Sutton & Barto eq. 9.1).

    Args:
        w: (d,), X: (S, d), v_pi: (S,), mu: (S,).

    Returns:
        float.
    """
    error = np.asarray(v_pi, dtype=float) - np.asarray(X, dtype=float) @ np.asarray(w, dtype=float)
    return float(np.sum(np.asarray(mu, dtype=float) * error ** 2))


def expected_semi_gradient_dp(w0, X, P_pi, r_pi, gamma, alpha, n_sweeps):
    """Expected semi-gradient DP: every state updated at once, weighted uniformly.

    w <- w + alpha / S * sum_s (r_pi(s) + gamma sum_s' P_pi(s, s') w . x(s') - w . x(s)) x(s),
    ``n_sweeps`` times (Sutton & Barto section 11.2, Figure 11.2 right).

    Args:
        w0: initial weights, shape (d,).
        X: features, shape (S, d).
        P_pi: (S, S) transition probabilities under the target policy pi.
        r_pi: (S,) expected rewards under pi.
        gamma: discount factor.
        alpha: step size.
        n_sweeps: int.

    Returns:
        the weights before and after every sweep, shape (n_sweeps + 1, d).
    """
    X, P_pi, r_pi = (np.asarray(a, dtype=float) for a in (X, P_pi, r_pi))
    w = np.array(w0, dtype=float)
    history = np.zeros((n_sweeps + 1, len(w)))
    history[0] = w
    for k in range(n_sweeps):
        values = X @ w
        deltas = r_pi + gamma * P_pi @ values - values
        w = w + alpha / len(X) * (deltas @ X)
        history[k + 1] = w
    return history


# --- Experiments -----------------------------------------------------------------------------

def random_walk_episodes_visits(n_episodes, rng, n_states=1000, max_jump=100, n_groups=10, chunk=20_000):
    """Simulate ``n_episodes`` episodes of the 1000-state random walk's random policy at once.

    Returns:
        (counts, outcomes): counts of shape (n_episodes, n_groups) the visits to each
        aggregation group per episode, outcomes of shape (n_episodes,) the final reward +-1.
    """
    counts = np.zeros((n_episodes, n_groups), dtype=np.int64)
    outcomes = np.zeros(n_episodes)
    size = n_states // n_groups
    for begin in range(0, n_episodes, chunk):
        alive = np.arange(begin, min(begin + chunk, n_episodes))  # the episodes not yet ended
        state = np.full(len(alive), n_states // 2)  # and their states
        while len(alive):
            counts[alive, (state - 1) // size] += 1  # one visit per episode: no repeated index
            state = state + rng.integers(1, max_jump + 1, size=len(alive)) * np.where(
                rng.random(len(alive)) < 0.5, -1, 1)
            left, right = state < 1, state > n_states
            outcomes[alive[left]], outcomes[alive[right]] = -1.0, 1.0
            going = ~(left | right)
            alive, state = alive[going], state[going]
    return counts, outcomes


def gradient_mc_aggregation(n_episodes, alpha, rng, n_groups=10):
    """Gradient MC with state aggregation on the 1000-state walk (Figure 9.1), w starting at 0.

    With gamma = 1 every return of an episode equals its final reward G, and with one-hot
    features k visits to a group move its weight to G + (1 - alpha)^k (w - G): exactly the k
    sequential updates of ``gradient_mc_update``, done per episode, and the episodes' updates
    in closed form.

    Returns:
        w after ``n_episodes`` episodes, shape (n_groups,).
    """
    counts, outcomes = random_walk_episodes_visits(n_episodes, rng, n_groups=n_groups)
    # From w = 0, w_{e+1} = G_e + d_e (w_e - G_e) per group ends at
    # sum_e (1 - d_e) G_e prod_{k > e} d_k, with d_e = (1 - alpha)^{k_e}: the products as sums
    # of logs over the later episodes.
    log_decay = counts * np.log1p(-alpha)  # (n_episodes, n_groups)
    later = np.cumsum(log_decay[::-1], axis=0)[::-1] - log_decay
    return np.sum(-np.expm1(log_decay) * outcomes[:, None] * np.exp(later), axis=0)


def semi_gradient_td0_aggregation(n_episodes, alpha, rng, n_groups=10, n_states=1000, max_jump=100,
                                  average_from=None):
    """Semi-gradient TD(0) with state aggregation on the 1000-state walk (Figure 9.2 left), w
    starting at 0. Each step is ``semi_gradient_td0_update`` with one-hot features (written on
    scalars: a plain loop is faster than numpy on vectors of 10).

    Args:
        average_from: None, or an episode number: then also return the average of w over the
            steps of episodes ``average_from`` .. n_episodes - 1 (iterate averaging, which
            removes most of the step-to-step noise of a constant step size).

    Returns:
        w after the last episode, shape (n_groups,); with ``average_from``, (w, averaged w).
    """
    size = n_states // n_groups
    w = [0.0] * n_groups
    total, steps = [0.0] * n_groups, 0
    start = n_states // 2
    for episode in range(n_episodes):
        state, averaging = start, average_from is not None and episode >= average_from
        while True:
            # 512 draws at a time: far more than any episode's steps need on average
            jumps = rng.integers(1, max_jump + 1, size=512) * np.where(rng.random(512) < 0.5, -1, 1)
            done = False
            for jump in jumps.tolist():
                nxt = state + jump
                group = (state - 1) // size
                if nxt < 1 or nxt > n_states:
                    w[group] += alpha * ((-1.0 if nxt < 1 else 1.0) - w[group])
                    done = True
                else:
                    w[group] += alpha * (w[(nxt - 1) // size] - w[group])
                if averaging:
                    for g in range(n_groups):
                        total[g] += w[g]
                    steps += 1
                if done:
                    break
                state = nxt
            if done:
                break
    w = np.array(w)
    return w if average_from is None else (w, np.array(total) / max(steps, 1))


def aggregation_matrix(n_states=1000, n_groups=10) -> np.ndarray:
    """X of state aggregation for the non-terminal states 1..n_states, shape (n_states, n_groups)."""
    return aggregation_features(np.arange(1, n_states + 1), n_states, n_groups)


def mc_projection(X, v_pi, mu) -> np.ndarray:
    """argmin_w VE(w): the mu-weighted least-squares fit of v_pi, where gradient MC converges."""
    weighted = X.T * mu
    return np.linalg.solve(weighted @ X, weighted @ v_pi)


def baird_semi_gradient_td(w0, n_steps, alpha, gamma, rng):
    """Off-policy semi-gradient TD(0) on Baird's counterexample (Figure 11.2 left): behave with
    b, learn about pi, importance ratio rho = pi(A|S) / b(A|S) (7 for solid, 0 for dashed).

    Returns:
        the weights before and after every step, shape (n_steps + 1, 8).
    """
    from rlcourse.envs import baird
    X = baird.features()
    w = np.array(w0, dtype=float)
    history = np.zeros((n_steps + 1, len(w)))
    history[0] = w
    state = int(rng.integers(7))
    for t in range(n_steps):
        solid = rng.random() < 1 / 7
        nxt = baird.LOWER if solid else int(rng.integers(6))
        if solid:  # rho = 7; for dashed rho = 0 and nothing changes
            delta = gamma * X[nxt] @ w - X[state] @ w
            w = w + alpha * 7.0 * delta * X[state]
        history[t + 1] = w
        state = nxt
    return history


def baird_expected_tdc(w0, n_sweeps, alpha, beta, gamma):
    """Expected TDC (gradient-corrected TD) on Baird's counterexample, state weighting uniform
    (the behaviour policy's), Sutton & Barto Figure 11.6:

        w <- w + alpha (E[rho delta x] - gamma E[rho x'] x^T v)... in expectation over s ~ mu_b,
        v <- v + beta E[rho (delta - v . x) x].

    Returns:
        (w history, v history), each of shape (n_sweeps + 1, 8).
    """
    from rlcourse.envs import baird
    X = baird.features()
    w, v = np.array(w0, dtype=float), np.zeros(X.shape[1])
    ws, vs = [w.copy()], [v.copy()]
    mu = np.full(7, 1 / 7)
    # under pi every next state is the lower one; E_b[rho ...] = E_pi[...]
    x_next = np.tile(X[baird.LOWER], (7, 1))
    for _ in range(n_sweeps):
        delta = gamma * x_next @ w - X @ w
        xv = X @ v
        w = w + alpha * ((mu * delta) @ X - gamma * (mu * xv) @ x_next)
        v = v + beta * ((mu * (delta - xv)) @ X)
        ws.append(w.copy())
        vs.append(v.copy())
    return np.array(ws), np.array(vs)


def projected_bellman_error(w, X, P_pi, r_pi, gamma, mu) -> float:
    """PBE(w) = || Pi (B_pi v_w - v_w) ||^2_mu, the mu-weighted projection of the Bellman error
    onto the span of the features (Sutton & Barto eq. 11.22)."""
    X, mu = np.asarray(X, dtype=float), np.asarray(mu, dtype=float)
    values = X @ w
    bellman = r_pi + gamma * P_pi @ values - values
    weighted = X.T * mu
    coefficients = np.linalg.solve(weighted @ X, weighted @ bellman)
    projected = X @ coefficients
    return float(np.sum(mu * projected ** 2))


def baird_dp_arrays(gamma=0.99):
    """(X, P_pi, r_pi) of Baird's counterexample under the target policy."""
    from rlcourse.envs import baird
    p = np.einsum("sa,sat->st", baird.target_policy(), baird.transition_matrix())
    return baird.features(), p, np.zeros(7)


def random_walk_trajectories(n_runs, n_episodes, rng, n_states=1000, max_jump=100):
    """Simulate ``n_runs`` x ``n_episodes`` episodes of the 1000-state walk's random policy at once.

    The random policy does not look at w, so these trajectories serve every learner and step size
    (common random numbers): ``nstep_td_aggregation_errors`` replays them.

    Returns:
        (states, lengths, outcomes): states, int array of shape (n_runs, n_episodes, L), the
        non-terminal states S_0 .. S_{T-1} of each episode (S_0 = n_states // 2), padded with 0
        after T; lengths, int array (n_runs, n_episodes), T of each episode (L = its maximum);
        outcomes, float array (n_runs, n_episodes), the final reward R_T, -1 or +1 (every other
        reward is 0).
    """
    if n_runs < 1 or n_episodes < 1:
        raise ValueError(f"n_runs and n_episodes must be >= 1, got {n_runs} and {n_episodes}")
    total = n_runs * n_episodes
    state = np.full(total, n_states // 2)
    lengths, outcomes = np.zeros(total, dtype=np.int64), np.zeros(total)
    columns, alive = [], np.arange(total)
    while len(alive):
        column = np.zeros(total, dtype=np.int64)
        column[alive] = state[alive]
        columns.append(column)
        lengths[alive] += 1
        jumps = rng.integers(1, max_jump + 1, size=len(alive)) * np.where(rng.random(len(alive)) < 0.5, -1, 1)
        state[alive] += jumps
        left, right = state[alive] < 1, state[alive] > n_states
        outcomes[alive[left]], outcomes[alive[right]] = -1.0, 1.0
        alive = alive[~(left | right)]
    states = np.stack(columns, axis=1).reshape(n_runs, n_episodes, -1)
    return states, lengths.reshape(n_runs, n_episodes), outcomes.reshape(n_runs, n_episodes)


def _checked_ns_alphas(ns, alphas):
    ns, alphas = np.asarray(ns, dtype=np.int64), np.asarray(alphas, dtype=float)
    if ns.ndim != 1 or alphas.ndim != 1 or len(ns) == 0 or len(alphas) == 0 or ns.min() < 1:
        raise ValueError(f"ns (ints >= 1) and alphas must be non-empty 1-d, got {ns!r} and {alphas!r}")
    return ns, alphas


@functools.lru_cache(maxsize=1)
def _random_walk_true_values():
    from rlcourse.envs.random_walk_1000 import RandomWalk1000Env
    values = RandomWalk1000Env().true_values()
    values.flags.writeable = False
    return values


def nstep_td_aggregation_errors(trajectories, ns, alphas, v_pi, n_groups=20):
    """n-step semi-gradient TD with state aggregation on given random-walk trajectories, every n
    and every alpha at once (Sutton & Barto Figure 9.2 right), w starting at 0, gamma = 1.

    Each run's episodes follow each other with w carried over. Intermediate rewards are 0, so
    G_{tau:tau+n} is the final reward if tau + n >= T and w[group(S_{tau+n})] otherwise; the
    updates of one episode done in the order tau = 0 .. T-1, each with the current w, are exactly
    the book's algorithm (the update of tau happens at time tau + n - 1, after all earlier ones,
    and the rest after termination). The lanes (run, n, alpha) are updated together, one tau at a
    time; within an episode the runs are sorted by decreasing length, so the runs still going at
    tau are a prefix and only their lanes are touched.

    Args:
        trajectories: (states, lengths, outcomes) from ``random_walk_trajectories``, with
            states of shape (R, E, L).
        ns: ints >= 1, shape (N,).
        alphas: step sizes, shape (A,).
        v_pi: true values of states 1..n_states, shape (n_states,), n_states divisible by n_groups.
        n_groups: number of groups of equal size.

    Returns:
        float array of shape (N, A, R, E): the RMS error over the states (uniform weight) of w
        at the end of each episode.
    """
    states, lengths, outcomes = trajectories
    ns, alphas = _checked_ns_alphas(ns, alphas)
    v_pi = np.asarray(v_pi, dtype=float)
    if len(v_pi) % n_groups:
        raise ValueError(f"{len(v_pi)} states do not split into {n_groups} equal groups")
    n_runs, n_episodes, _ = states.shape
    size = len(v_pi) // n_groups
    # per-group means of v and v^2: mean_s (v(s) - w_g)^2 = mean_g (m2_g - 2 w_g m1_g + w_g^2)
    m1 = v_pi.reshape(n_groups, size).mean(axis=1)
    m2 = (v_pi ** 2).reshape(n_groups, size).mean(axis=1)
    w = np.zeros((n_runs, len(ns), len(alphas), n_groups))  # lanes (run, n, alpha)
    base = (np.arange(n_runs * len(ns) * len(alphas)) * n_groups).reshape(n_runs, len(ns), len(alphas))
    errors = np.zeros((n_runs, len(ns), len(alphas), n_episodes))
    for e in range(n_episodes):
        order = np.argsort(-lengths[:, e], kind="stable")
        length, final = lengths[order, e], outcomes[order, e]
        groups = np.maximum(states[order, e, :length[0]] - 1, 0) // size  # (R, L_e), padding -> group 0
        flat = np.ascontiguousarray(w[order]).reshape(-1)
        running = n_runs
        for tau in range(length[0]):
            while length[running - 1] <= tau:
                running -= 1
            lanes = base[:running]  # the runs still in their episode: a prefix of flat
            current = lanes + groups[:running, tau, None, None]
            ahead = tau + ns  # (N,)
            inside = ahead < length[:running, None]  # (running, N)
            boot = lanes + groups[np.arange(running)[:, None], np.minimum(ahead, length[0] - 1)][:, :, None]
            target = np.where(inside[:, :, None], flat[boot], final[:running, None, None])
            value = flat[current]
            flat[current] = value + alphas * (target - value)
        w[order] = flat.reshape(w.shape)
        errors[..., e] = np.sqrt(np.maximum(np.mean(m2 - 2 * w * m1 + w ** 2, axis=-1), 0.0))
    return np.moveaxis(errors, 0, 2)


def nstep_td_study(ns, alphas, n_runs, n_episodes, rng, n_groups=20):
    """Sutton & Barto Figure 9.2 (right): the RMS error of n-step semi-gradient TD (state
    aggregation, w from 0) over the 1000 states at the end of each of the first ``n_episodes``
    episodes, averaged over the episodes; every (n, alpha) sees the same ``n_runs`` x
    ``n_episodes`` trajectories, drawn from ``rng``.

    Returns:
        float array of shape (len(ns), len(alphas), n_runs): each run's average over episodes
        (the figure's curve is its mean over runs).
    """
    _checked_ns_alphas(ns, alphas)
    trajectories = random_walk_trajectories(n_runs, n_episodes, rng)
    return nstep_td_aggregation_errors(trajectories, ns, alphas, _random_walk_true_values(), n_groups).mean(axis=-1)
