"""The checks that the exercise notebooks' test cells call.

Each check turns what the student's code returned into plain numbers (a numpy array of the
expected dtype and shape) before comparing, so a returned object never decides its own
equality, and fails with an ``AssertionError`` that says what was tried, what was expected
and what came back.
"""
import numpy as np


class CheckFailed(AssertionError):
    """A test cell's check failed; the message is written for the student."""


def _show(value) -> str:
    text = np.array2string(np.asarray(value), precision=6, separator=", ", threshold=20)
    return text if len(text) <= 400 else text[:400] + " ..."


def as_array(value, what: str, shape=None, dtype=float) -> np.ndarray:
    """``value`` as a numpy array of ``dtype`` (and ``shape``, if given), or a clear failure.

    Args:
        value: what the student's code returned.
        what: the call that produced it, as the student would write it.
        shape: the required shape, a tuple, or None for any.
        dtype: float, int or bool.
    """
    try:
        array = np.array(value, dtype=float if dtype is int else dtype)
    except (TypeError, ValueError) as error:
        raise CheckFailed(f"{what} should return numbers, but returned {value!r} ({error})") from None
    if shape is not None and array.shape != tuple(shape):
        raise CheckFailed(f"{what} should return shape {tuple(shape)}, but returned shape "
                          f"{array.shape}: {_show(array)}")
    if dtype is int:
        if not np.all(np.isfinite(array)) or np.any(array != np.round(array)):
            raise CheckFailed(f"{what} should return whole numbers, but returned {_show(array)}")
        array = array.astype(np.int64)
    return array


def check_close(got, expected, what: str, atol: float = 1e-8, rtol: float = 1e-6) -> None:
    """Fail unless ``got`` has ``expected``'s shape and matches it within the tolerances."""
    expected = np.asarray(expected, dtype=float)
    got = as_array(got, what, shape=expected.shape)
    if not np.all(np.isfinite(got) == np.isfinite(expected)):
        raise CheckFailed(f"{what}: expected {_show(expected)}, got {_show(got)} "
                          "(look for a division by zero or an overflow)")
    finite = np.isfinite(expected)
    if not (np.allclose(got[finite], expected[finite], atol=atol, rtol=rtol)
            and np.array_equal(got[~finite], expected[~finite])):
        raise CheckFailed(f"{what}: expected {_show(expected)}, got {_show(got)}")


def check_equal(got, expected, what: str) -> None:
    """Fail unless ``got`` equals the integer (array) ``expected`` exactly."""
    expected = np.asarray(expected, dtype=np.int64)
    got = as_array(got, what, shape=expected.shape, dtype=int)
    if not np.array_equal(got, expected):
        raise CheckFailed(f"{what}: expected {_show(expected)}, got {_show(got)}")


def check_in(got, allowed, what: str) -> None:
    """Fail unless ``got`` is one integer from ``allowed``."""
    value = int(as_array(got, what, shape=(), dtype=int))
    if value not in set(int(a) for a in allowed):
        raise CheckFailed(f"{what}: expected one of {sorted(set(int(a) for a in allowed))}, got {value}")


def check_fraction(count: int, n: int, p: float, what: str, z: float = 5.0) -> None:
    """Fail unless ``count`` successes in ``n`` draws fit a probability ``p``.

    The tolerance is ``z`` binomial standard deviations (at least one draw), so a correct
    implementation fails with probability below 1e-6 for z = 5 and a seeded check repeats.
    """
    fraction = count / n
    tolerance = max(z * np.sqrt(p * (1 - p) / n), 1.0 / n)
    if abs(fraction - p) > tolerance:
        raise CheckFailed(f"{what}: expected a fraction of {p:.4f} (+- {tolerance:.4f} over {n} draws), "
                          f"got {fraction:.4f} ({count} of {n})")


def check_share(picks, value: int, p: float, what: str, z: float = 5.0) -> None:
    """Fail unless the share of ``picks`` equal to ``value`` fits a probability ``p``
    (``check_fraction`` over every element of ``picks``)."""
    picks = as_array(picks, what, dtype=int)
    if picks.size == 0:
        raise CheckFailed(f"{what}: no picks came back")
    check_fraction(int(np.sum(picks == value)), picks.size, p, what, z)


def check_between(got, low: float, high: float, what: str) -> None:
    """Fail unless the number ``got`` lies in ``[low, high]``."""
    value = float(as_array(got, what, shape=()))
    if not low <= value <= high:
        raise CheckFailed(f"{what}: expected a value between {low:.4f} and {high:.4f}, got {value:.4f}")


def check_policy_on(got, allowed, what: str, deterministic: bool = False) -> None:
    """Fail unless ``got`` is a policy of shape ``allowed.shape`` (S, A) whose every row is a
    probability distribution (within 1e-8) with all its probability on the actions that the
    boolean ``allowed`` marks (any split among them; ``deterministic``: all on one of them)."""
    allowed = np.asarray(allowed, dtype=bool)
    policy = as_array(got, what, shape=allowed.shape)
    sums = policy.sum(axis=-1)
    if np.any(policy < -1e-9) or not np.allclose(sums, 1.0, atol=1e-8, rtol=0):
        raise CheckFailed(f"{what}: every state's probabilities should be at least 0 and sum to 1, "
                          f"got sums {_show(sums)}")
    wrong = np.flatnonzero(np.any(~allowed & (np.abs(policy) > 1e-9), axis=-1))
    if wrong.size:
        raise CheckFailed(f"{what}: probability on actions that are not allowed (not greedy) in "
                          f"states {wrong[:10].tolist()}{' ...' if wrong.size > 10 else ''}")
    split = np.flatnonzero(~np.all((policy == 0) | (policy == 1), axis=-1))
    if deterministic and split.size:
        raise CheckFailed(f"{what}: should put probability 1 on one action per state, but splits it "
                          f"in states {split[:10].tolist()}{' ...' if split.size > 10 else ''}")


class StepBudget:
    """Wrap an environment so that a runaway loop fails a check instead of hanging.

    After ``limit`` calls to ``step`` in one episode, the next call raises ``CheckFailed``
    with ``message``. Everything else passes through to the wrapped environment.
    """

    def __init__(self, env, limit: int, message: str):
        self._env, self._limit, self._message = env, limit, message
        self.steps = 0
        self.reset_seeds = []

    def __getattr__(self, name):
        return getattr(self._env, name)

    def reset(self, *, seed=None, options=None):
        self.steps = 0
        self.reset_seeds.append(seed)
        return self._env.reset(seed=seed, options=options)

    def step(self, action):
        if self.steps >= self._limit:
            raise CheckFailed(self._message)
        self.steps += 1
        return self._env.step(action)
