"""Chapter 7: model-based RL with a tabular model: Dyna-Q, Dyna-Q+ and certainty equivalence.

A ``TabularModel`` holds what a deterministic environment did the last time each (s, a) was
tried: arrays of shape (S, A) for the reward, the next state and whether it was terminal, and
which pairs were ever tried. Dyna-Q plans with it; Dyna-Q+ also keeps, per pair, the real time
step at which it was last tried, so that tau(s, a), the number of real steps since then, gives
the exploration bonus kappa * sqrt(tau).

The Dyna-Q+ of this chapter is the variant of Sutton & Barto's Figure 8.4 and its footnote: the
bonus is added to the rewards of *planning* updates only (never to real rewards), and in
planning every action of a previously observed state may be chosen; an action never tried there
is modelled as leading back to the same state with reward 0 (and tau counts from step 0).

The maximum-likelihood model of a stochastic MDP is built from counts and planned with chapter
3's value iteration (``solutions.dp``): certainty equivalence.
"""
from dataclasses import dataclass, field

import numpy as np

from rlcourse.envs.tabular import FiniteMDP
from solutions.dp import value_iteration
from solutions.td_control import epsilon_greedy_action


@dataclass
class TabularModel:
    """A deterministic tabular model, Model(s, a) -> (R, S', terminated), for S states, A actions.

    Attributes (all of shape (S, A)):
        reward: float, the reward last seen after (s, a); 0 where never tried.
        next_state: int64, the next state last seen; s itself where never tried.
        terminated: bool, whether that next state was terminal; False where never tried.
        tried: bool, whether (s, a) was ever tried in the real environment.
        last_tried: int64, the real time step (``steps`` just after it) at which (s, a) was last
            tried; 0 where never tried (Dyna-Q+ only).
        steps: int, the number of real steps taken so far (Dyna-Q+ only).
    """

    reward: np.ndarray
    next_state: np.ndarray
    terminated: np.ndarray
    tried: np.ndarray
    last_tried: np.ndarray
    steps: int = 0

    @classmethod
    def empty(cls, n_states: int, n_actions: int) -> "TabularModel":
        """A model in which nothing was tried yet: every action leads back with reward 0."""
        if n_states < 1 or n_actions < 1:
            raise ValueError(f"a model needs n_states >= 1 and n_actions >= 1, got {n_states}, {n_actions}")
        shape = (n_states, n_actions)
        return cls(reward=np.zeros(shape), next_state=np.repeat(np.arange(n_states)[:, None], n_actions, axis=1),
                   terminated=np.zeros(shape, dtype=bool), tried=np.zeros(shape, dtype=bool),
                   last_tried=np.zeros(shape, dtype=np.int64))


@dataclass
class DynaRun:
    """What ``dyna_q`` returns: the table Q (S, A), the length of each finished episode, the
    reward of every real step (shape (n_steps,)) and the model at the end."""

    q: np.ndarray
    lengths: np.ndarray
    rewards: np.ndarray
    model: TabularModel = field(repr=False)


# --- Exercises -------------------------------------------------------------------------------

def update_model(model, state, action, reward, next_state, terminated):
    """Step (e) of tabular Dyna-Q: Model(S, A) <- R, S' (a deterministic environment).

    Overwrites the entries of (state, action) with what was just seen and marks the pair as
    tried; nothing else changes (in particular not the Dyna-Q+ clock).

    Args:
        model: the TabularModel, changed in place.
        state, action: ints, the pair just tried.
        reward: float, R.
        next_state: int, S'.
        terminated: bool, whether S' is terminal.
    """
    model.reward[state, action] = reward
    model.next_state[state, action] = next_state
    model.terminated[state, action] = terminated
    model.tried[state, action] = True


def sample_previous(model, rng):
    """A random previously observed state and a random action previously taken in it.

    The state is drawn uniformly among the states in which some action was tried, then the
    action uniformly among the actions tried in that state (so a pair's probability is
    1 / (number of observed states * number of actions tried in its state)).

    Args:
        model: the TabularModel (at least one pair tried; numpy raises ValueError otherwise).
        rng: numpy Generator, the only source of randomness.

    Returns:
        (state, action), two ints.
    """
    states = np.flatnonzero(model.tried.any(axis=1))
    state = int(states[rng.integers(states.size)])
    actions = np.flatnonzero(model.tried[state])
    return state, int(actions[rng.integers(actions.size)])


def q_update(q, state, action, reward, next_state, terminated, alpha, gamma):
    """One Q-learning update, Q(S, A) += alpha [R + gamma max_a Q(S', a) - Q(S, A)] in place,
    with max_a Q(S', a) taken as 0 when S' is terminal. Returns the TD error (float)."""
    bootstrap = 0.0 if terminated else np.max(q[next_state])
    delta = reward + gamma * bootstrap - q[state, action]
    q[state, action] += alpha * delta
    return float(delta)


def dyna_q_step(q, model, state, action, reward, next_state, terminated, n, alpha, gamma, rng):
    """Steps (d)-(f) of tabular Dyna-Q after one real transition (S, A, R, S').

    (d) the direct Q-learning update from the real transition; (e) ``update_model``; (f) n
    planning updates, each from a pair drawn by ``sample_previous(model, rng)`` and the model's
    R, S' and terminated for it. Every update is ``q_update`` with ``alpha`` and ``gamma``.

    Args:
        q: float array (S, A), changed in place.
        model: the TabularModel, changed in place.
        state, action, reward, next_state, terminated: the real transition.
        n: the number of planning updates (>= 0).
        alpha, gamma: step size and discount.
        rng: numpy Generator, used only by ``sample_previous``.
    """
    q_update(q, state, action, reward, next_state, terminated, alpha, gamma)
    update_model(model, state, action, reward, next_state, terminated)
    for _ in range(n):
        s, a = sample_previous(model, rng)
        q_update(q, s, a, model.reward[s, a], model.next_state[s, a], model.terminated[s, a],
                 alpha, gamma)


def planning_reward(model, state, action, kappa):
    """Dyna-Q+'s planning reward r + kappa * sqrt(tau) for one pair.

    r is the model's reward of (state, action) and tau = model.steps - model.last_tried[state,
    action], the number of real steps since the pair was last tried (since step 0 if never).

    Returns:
        float.
    """
    tau = model.steps - model.last_tried[state, action]
    return float(model.reward[state, action] + kappa * np.sqrt(tau))


def dyna_q_plus_step(q, model, state, action, reward, next_state, terminated, n, alpha, gamma,
                     kappa, rng):
    """One real step of Dyna-Q+ (the variant of this chapter), after the transition (S, A, R, S').

    1. The direct update ``q_update`` with the real reward R (no bonus).
    2. ``update_model``, then the clock: ``model.steps`` grows by 1 (it counts real steps, across
       episodes) and ``model.last_tried[S, A]`` is set to the new ``model.steps`` (tau(S, A) = 0).
    3. n planning updates: a state drawn uniformly among the observed states (those in which
       some action was tried), then *any* action uniformly (a never-tried one leads back to the
       same state with reward 0, as the model was made), each a ``q_update`` with the reward
       ``planning_reward(model, s, a, kappa)`` and the model's S' and terminated.

    Args:
        as ``dyna_q_step``, plus kappa (>= 0), the weight of the bonus.
    """
    q_update(q, state, action, reward, next_state, terminated, alpha, gamma)
    update_model(model, state, action, reward, next_state, terminated)
    model.steps += 1
    model.last_tried[state, action] = model.steps
    observed = np.flatnonzero(model.tried.any(axis=1))
    n_actions = q.shape[1]
    for _ in range(n):
        s = int(observed[rng.integers(observed.size)])
        a = int(rng.integers(n_actions))
        q_update(q, s, a, planning_reward(model, s, a, kappa), model.next_state[s, a],
                 model.terminated[s, a], alpha, gamma)


def maximum_likelihood_model(counts, reward_sums):
    """The maximum-likelihood model of a finite MDP from counts of observed transitions.

    P(s' | s, a) = N(s, a, s') / N(s, a) and R(s, a) = (sum of rewards seen after (s, a)) /
    N(s, a), with N(s, a) = sum_s' N(s, a, s'). A pair never tried (N(s, a) = 0) is modelled as
    staying in s with reward 0: P(s | s, a) = 1, R(s, a) = 0.

    Args:
        counts: int array (S, A, S), N(s, a, s').
        reward_sums: float array (S, A), the sum of the rewards observed after (s, a) (0 where
            N(s, a) = 0).

    Returns:
        (P, R): float arrays of shapes (S, A, S) (every row sums to 1) and (S, A).
    """
    counts = np.asarray(counts)
    visits = counts.sum(axis=2)  # N(s, a), shape (S, A)
    stay = (visits == 0)[:, :, None] * np.eye(len(counts))[:, None, :]  # P(s | s, a) = 1 if never tried
    P = counts / np.maximum(visits, 1)[:, :, None] + stay
    R = reward_sums / np.maximum(visits, 1)  # the reward sums of pairs never tried are 0
    return P, R


def certainty_equivalence(P, R, terminal, gamma, theta=1e-10):
    """Plan with a learned model as if it were true (certainty equivalence): chapter 3's value
    iteration, ``value_iteration(mdp, theta)``, on the FiniteMDP (P, R, terminal, gamma).

    Args:
        P, R: the learned model, shapes (S, A, S) and (S, A) (for example from
            ``maximum_likelihood_model``).
        terminal: bool array (S,), the states known to be terminal.
        gamma: discount factor, below 1 (a learned model may hold loops that never end).
        theta: value iteration's stopping tolerance.

    Returns:
        (v, pi): the model's optimal values, shape (S,), and its greedy policy, shape (S, A).
    """
    v, pi, _ = value_iteration(FiniteMDP(P, R, terminal, gamma), theta=theta)
    return v, pi


# --- Given code --------------------------------------------------------------------------------

def count_transitions(n_states, n_actions, states, actions, rewards, next_states):
    """Counts N(s, a, s') (int64, (S, A, S)) and reward sums (float, (S, A)) of transitions
    given as four arrays of equal length."""
    counts = np.zeros((n_states, n_actions, n_states), dtype=np.int64)
    np.add.at(counts, (np.asarray(states), np.asarray(actions), np.asarray(next_states)), 1)
    reward_sums = np.zeros((n_states, n_actions))
    np.add.at(reward_sums, (np.asarray(states), np.asarray(actions)), np.asarray(rewards, dtype=float))
    return counts, reward_sums


def dyna_q(env, n, alpha, gamma, epsilon, rng, n_episodes=None, n_steps=None, kappa=None,
           step=None):
    """Tabular Dyna-Q (``kappa=None``) or Dyna-Q+ (``kappa`` given) in a gymnasium environment.

    Acts epsilon-greedily on Q (ties broken at random, chapter 4's ``epsilon_greedy_action``),
    and after each real step calls ``dyna_q_step`` (or ``dyna_q_plus_step``). Runs until
    ``n_episodes`` episodes have ended or ``n_steps`` real steps were taken, whichever is given
    (or comes first). Q starts at 0.

    Args:
        env: an environment with Discrete observations and actions.
        n: planning updates per real step.
        alpha, gamma, epsilon: step size, discount, exploration probability.
        rng: numpy Generator for every random choice of the agent.
        n_episodes, n_steps: when to stop (at least one of them).
        kappa: Dyna-Q+'s bonus weight, or None for Dyna-Q.
        step: the step function to use instead of the default (for testing).

    Returns:
        DynaRun.
    """
    if n_episodes is None and n_steps is None:
        raise ValueError("give n_episodes or n_steps")
    n_states, n_actions = env.observation_space.n, env.action_space.n
    q = np.zeros((n_states, n_actions))
    model = TabularModel.empty(n_states, n_actions)
    if step is None:
        step = dyna_q_step if kappa is None else dyna_q_plus_step
    extra = () if kappa is None else (kappa,)
    lengths, rewards = [], []
    state, _ = env.reset()
    length = 0
    while (n_episodes is None or len(lengths) < n_episodes) and (n_steps is None or len(rewards) < n_steps):
        action = epsilon_greedy_action(q[state], epsilon, rng)
        next_state, reward, terminated, truncated, _ = env.step(action)
        step(q, model, state, action, reward, next_state, terminated, n, alpha, gamma, *extra, rng)
        rewards.append(reward)
        length += 1
        state = next_state
        if terminated or truncated:
            lengths.append(length)
            length = 0
            state, _ = env.reset()
    return DynaRun(q, np.array(lengths, dtype=np.int64), np.array(rewards, dtype=float), model)
