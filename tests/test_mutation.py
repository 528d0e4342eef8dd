"""The mutation tool's own parts: generating mutants, sampling them, the list of equivalents.

Grading mutants is slow and is not tested here (``make mutation`` does it).
"""
import ast
import importlib.util
import textwrap

import pytest

from autograder.authoring.notebooks import all_assignments
from tests.conftest import REPO

_SPEC = importlib.util.spec_from_file_location("mutation", REPO / "tools" / "mutation.py")
mutation = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(mutation)

EXAMPLE = textwrap.dedent('''
    def example(q, values, eps):
        """Docstring with 1 + 2 < 3 in it, never mutated."""
        total = np.sum(values, axis=0) + 1
        best = np.argmax(q)
        if eps < 0.5 and not values.any():
            total -= max(q)
        message = f"{total + 1}"
        return total * 2, best
''')


def _keys(source=EXAMPLE):
    mutants, skipped = mutation.mutants_of_source(source)
    return {m.key: m for m in mutants}, skipped


def test_every_operator_family_is_generated():
    keys, _ = _keys()
    expected = {
        "example: `np.sum(values, axis=0) + 1` -> `(np.sum(values, axis=0) - 1)`",  # arithmetic
        "example: `eps < 0.5` -> `(eps <= 0.5)`", "example: `eps < 0.5` -> `(eps >= 0.5)`",  # comparison
        "example: `eps < 0.5 and not values.any()` -> `(eps < 0.5 or not values.any())`",  # boolean
        "example: `not values.any()` -> `values.any()`",
        "example: `1` -> `2`", "example: `0.5` -> `-0.5`", "example: `2` -> `3`",  # constants
        "example: `np.sum` -> `np.mean`",  # sum/mean
        "example: `np.argmax` -> `np.argmin`",  # argmax/argmin
        "example: `max` -> `min`",  # max/min
        "example: `np.sum(values, axis=0)` -> `np.sum(values)`",  # axis dropped
        "example: `np.sum(values, axis=0)` -> `np.sum(values, axis=1)`",  # axis changed
        "example: `total -= max(q)` -> `total += max(q)`",  # augmented assignment
        "example: drop `best = np.argmax(q)`", "example: drop `if eps < 0.5 and not values.any(): ...`",
    }
    assert expected <= set(keys), sorted(expected - set(keys))
    assert {m.family for m in keys.values()} == set(mutation.FAMILIES)


def test_mutants_are_single_point_changes_of_the_body_only():
    keys, skipped = _keys()
    reference_tree = ast.dump(ast.parse(EXAMPLE))
    for key, mutant in keys.items():
        assert ast.dump(ast.parse(mutant.source)) != reference_tree, key
        assert '"""Docstring with 1 + 2 < 3 in it, never mutated."""' in mutant.source, key
        if key != 'example: drop `message = f"{total + 1}"`':
            assert 'f"{total + 1}"' in mutant.source, f"{key}: f-strings (messages) are left alone"
        changed = [line for line in mutant.diff().splitlines() if line.startswith("-")]
        assert len(changed) >= 1, key
    assert skipped.not_compiling == 0 and skipped.identical == 0


def test_identical_and_uncompilable_mutants_are_skipped():
    keys, skipped = _keys("def f(x):\n    return x\n")
    assert set(keys) == {"f: drop `return x`"} and skipped.identical == 0
    # Dropping a statement whose replacement already reads "pass" yields the reference itself.
    keys, skipped = _keys("def f(x):\n    pass\n")
    assert keys == {} and skipped.identical == 1


def test_keys_are_unique_and_repeated_changes_are_numbered():
    keys, _ = _keys("def f(x):\n    a = x + 1\n    b = x + 1\n    return a, b\n")
    assert "f: `x + 1` -> `(x - 1)`" in keys and "f: `x + 1` -> `(x - 1)` #2" in keys


def test_generation_is_deterministic_and_sampling_follows_the_seed():
    assignment = all_assignments()[0]
    first, _ = mutation.assignment_mutants(assignment)
    second, _ = mutation.assignment_mutants(assignment)
    assert [m.key for m in first] == [m.key for m in second]
    a = mutation.sample(first, 10, seed=1)
    assert [m.key for m in a] == [m.key for m in mutation.sample(first, 10, seed=1)]
    assert [m.key for m in a] != [m.key for m in mutation.sample(first, 10, seed=2)]
    assert [m.key for m in a] == [m.key for m in first if m in a], "a sample keeps the mutants' order"
    assert mutation.sample(first, None, seed=1) == first == mutation.sample(first, 10_000, seed=1)


@pytest.mark.parametrize("assignment", all_assignments(), ids=lambda a: a.name)
def test_every_exercise_has_mutants_and_they_compile(assignment):
    mutants, _ = mutation.assignment_mutants(assignment)
    functions = {m.function for m in mutants}
    assert functions == {e.function.__name__ for e in assignment.exercises}
    assert len({m.key for m in mutants}) == len(mutants)
    for mutant in mutants:
        compile(mutant.source, mutant.key, "exec")


def _write(tmp_path, text):
    path = tmp_path / "equivalents.toml"
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def test_equivalents_list_parses(tmp_path):
    path = _write(tmp_path, '''
        [[equivalent]]
        assignment = "ch01_intro"
        mutant = "f: `a < b` -> `(a <= b)`"
        reason = "a and b are continuous draws: equal with probability 0"
    ''')
    assert mutation.load_equivalents(path) == {
        ("ch01_intro", "f: `a < b` -> `(a <= b)`"): "a and b are continuous draws: equal with probability 0"}
    assert mutation.load_equivalents(tmp_path / "missing.toml") == {}


@pytest.mark.parametrize("entry,problem", [
    ('assignment = "a"\nmutant = "m"', "lacks"),
    ('assignment = "a"\nmutant = "m"\nreason = ""', "one-line reason"),
    ('assignment = "a"\nmutant = "m"\nreason = """two\nlines"""', "one-line reason"),
])
def test_equivalents_list_rejects_bad_entries(tmp_path, entry, problem):
    path = _write(tmp_path, f"[[equivalent]]\n{entry}\n")
    with pytest.raises(ValueError, match=problem):
        mutation.load_equivalents(path)


def test_equivalents_list_rejects_duplicates(tmp_path):
    entry = '[[equivalent]]\nassignment = "a"\nmutant = "m"\nreason = "r"\n'
    with pytest.raises(ValueError, match="listed twice"):
        mutation.load_equivalents(_write(tmp_path, entry + entry))


def test_committed_equivalents_name_existing_mutants():
    equivalents = mutation.load_equivalents()
    existing = {(a.name, m.key) for a in all_assignments() for m in mutation.assignment_mutants(a)[0]}
    stale = set(equivalents) - existing
    assert not stale, f"equivalents that no longer name a mutant: {sorted(stale)}"


def test_only_keeps_the_mutants_whose_key_contains_a_text():
    keys, _ = _keys()
    mutants = list(keys.values())
    chosen = mutation.matching(mutants, ["np.argmax", "`max` -> `min`"])
    assert {m.key for m in chosen} == {"example: `np.argmax` -> `np.argmin`", "example: drop `best = np.argmax(q)`",
                                       "example: `max` -> `min`"}
    assert chosen == [m for m in mutants if m in chosen], "the selection keeps the mutants' order"
    assert mutation.matching(mutants, None) == mutants == mutation.matching(mutants, [])
    assert mutation.matching(mutants, ["no such change"]) == []
