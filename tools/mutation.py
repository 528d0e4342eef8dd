"""Mutation testing of the assignments: how many single-point changes to the answers lose points.

    python tools/mutation.py [ASSIGNMENT ...] [--seed S] [--max N] [--only TEXT ...] [--list] [--json FILE]

Each mutant is the reference answer of one exercise with one change to its body (the solution
region): an arithmetic or comparison operator flipped, a constant shifted by one, max/min,
argmax/argmin or sum/mean swapped, an axis changed or dropped, a boolean operator flipped or a
negation removed, one statement dropped. Each becomes one student, whose notebook is the
reference with that one function replaced, and all of an assignment's mutants are graded as one
class through the course's own grader (``rl-course-grade setup/release/grade``), with the
reference and the blank release as controls (full marks and zero, or the run is void). A mutant
is killed when it scores less than full marks. Mutants that do not compile, or whose code is
the reference's, are skipped and counted apart.

A survivor listed in ``tools/mutation_equivalents.toml`` (with the reason it cannot change any
result) is equivalent; any other survivor is a gap in the tests. The score is
killed / (mutants run - equivalent ones).

Slow (every mutant is a graded notebook): not part of the test suite. ``--max N`` grades a
sample of N mutants per assignment, the same sample for the same ``--seed``; ``--only TEXT``
(repeatable) grades only the mutants whose key contains one of the texts, e.g. to check the
survivors a stronger test was written for.
"""
import argparse
import ast
import copy
import difflib
import inspect
import json
import random
import resource
import sys
import tempfile
import textwrap
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

EQUIVALENTS = REPO / "tools" / "mutation_equivalents.toml"

ARITHMETIC = {ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult,
              ast.FloorDiv: ast.Div, ast.Mod: ast.FloorDiv, ast.Pow: ast.Mult}
COMPARISON = {ast.Lt: (ast.LtE, ast.GtE), ast.LtE: (ast.Lt, ast.Gt), ast.Gt: (ast.GtE, ast.LtE),
              ast.GtE: (ast.Gt, ast.Lt), ast.Eq: (ast.NotEq,), ast.NotEq: (ast.Eq,),
              ast.Is: (ast.IsNot,), ast.IsNot: (ast.Is,), ast.In: (ast.NotIn,), ast.NotIn: (ast.In,)}
BOOLEAN = {ast.And: ast.Or, ast.Or: ast.And}
# Function or method names swapped, with the family they belong to.
NAMES = {"max": ("min", "max/min"), "min": ("max", "max/min"),
         "maximum": ("minimum", "max/min"), "minimum": ("maximum", "max/min"),
         "amax": ("amin", "max/min"), "amin": ("amax", "max/min"),
         "argmax": ("argmin", "argmax/argmin"), "argmin": ("argmax", "argmax/argmin"),
         "sum": ("mean", "sum/mean"), "mean": ("sum", "sum/mean"),
         "nansum": ("nanmean", "sum/mean"), "nanmean": ("nansum", "sum/mean")}
FAMILIES = ("arithmetic", "comparison", "boolean", "constant", "max/min", "argmax/argmin",
            "sum/mean", "axis", "statement")


@dataclass(frozen=True)
class Mutant:
    """One single-point change to the reference source of one exercise function.

    ``key`` names the change without line numbers ("function: `old` -> `new`", with "#k" when
    the same change can be made at k places), so that the list of equivalents survives edits
    elsewhere in the function.
    """

    function: str
    family: str
    key: str
    source: str  # the whole mutated function, as the student's cell holds it
    reference: str

    def diff(self) -> str:
        lines = difflib.unified_diff(self.reference.splitlines(), self.source.splitlines(),
                                     lineterm="", n=0)
        return "\n".join(line for line in lines if not line.startswith(("---", "+++", "@@")))


@dataclass
class Skipped:
    not_compiling: int = 0
    identical: int = 0


# --- Generating mutants ------------------------------------------------------------------


def _offsets(source: str) -> list[int]:
    """Offset of the start of each line (1-based line numbers index it after a dummy 0)."""
    starts, total = [0, 0], 0
    for line in source.splitlines(keepends=True):
        total += len(line)
        starts.append(total)
    return starts


def _span(node, starts) -> tuple[int, int]:
    # col offsets are in UTF-8 bytes; the reference sources are ASCII inside code.
    return starts[node.lineno] + node.col_offset, starts[node.end_lineno] + node.end_col_offset


def _bracketed(node) -> str:
    text = ast.unparse(node)
    return f"({text})" if isinstance(node, (ast.BinOp, ast.BoolOp, ast.Compare, ast.UnaryOp,
                                            ast.IfExp, ast.Lambda, ast.NamedExpr)) else text


def _swap_name(node):
    """(mutated copy, family) for a max/min-like name or attribute, or None."""
    name = node.id if isinstance(node, ast.Name) else node.attr
    if name not in NAMES or (isinstance(node, ast.Name) and name == "sum"):  # no builtin mean
        return None
    other, family = NAMES[name]
    new = copy.copy(node)
    if isinstance(node, ast.Name):
        new.id = other
    else:
        new.attr = other
    return new, family


def _constant_changes(node):
    value = node.value
    if isinstance(value, bool):
        return [not value]
    if isinstance(value, (int, float)) and not isinstance(value, complex):
        return [value + 1, value - 1]
    return []


def _expression_mutations(node):
    """(node to replace, its replacement, family) for each mutation of expression ``node``."""
    if isinstance(node, ast.BinOp) and type(node.op) in ARITHMETIC:
        yield node, ast.BinOp(node.left, ARITHMETIC[type(node.op)](), node.right), "arithmetic"
    elif isinstance(node, ast.Compare):
        for i, op in enumerate(node.ops):
            for other in COMPARISON.get(type(op), ()):
                ops = list(node.ops)
                ops[i] = other()
                yield node, ast.Compare(node.left, ops, node.comparators), "comparison"
    elif isinstance(node, ast.BoolOp):
        yield node, ast.BoolOp(BOOLEAN[type(node.op)](), node.values), "boolean"
    elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not):
        yield node, node.operand, "boolean"
    elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        yield node, node.operand, "arithmetic"
    elif isinstance(node, ast.Constant):
        for value in _constant_changes(node):
            yield node, ast.Constant(value), "constant"
    elif isinstance(node, (ast.Name, ast.Attribute)):
        swapped = _swap_name(node)
        if swapped:
            yield node, swapped[0], swapped[1]
    elif isinstance(node, ast.Call):
        for i, keyword in enumerate(node.keywords):
            if keyword.arg != "axis":
                continue
            others = [k for j, k in enumerate(node.keywords) if j != i]
            yield node, ast.Call(node.func, node.args, others), "axis"
            if isinstance(keyword.value, ast.Constant) and isinstance(keyword.value.value, int):
                flipped = {0: 1, 1: 0}.get(keyword.value.value, 0)
                changed = others[:i] + [ast.keyword("axis", ast.Constant(flipped))] + others[i:]
                yield node, ast.Call(node.func, node.args, changed), "axis"


def _statement_mutations(statement):
    if isinstance(statement, ast.AugAssign) and type(statement.op) in ARITHMETIC:
        yield statement, ast.AugAssign(statement.target, ARITHMETIC[type(statement.op)](),
                                       statement.value), "arithmetic"
    yield statement, ast.Pass(), "statement"


def _sites(body):
    """Every (node, replacement, family) in the statements ``body``, in source order."""
    found = []
    for statement in body:
        for node in ast.walk(statement):
            if isinstance(node, ast.stmt):
                found += _statement_mutations(node)
            elif isinstance(node, ast.expr) and not isinstance(node, ast.JoinedStr):
                found += _expression_mutations(node)
    skip = {id(n) for s in body for j in ast.walk(s) if isinstance(j, ast.JoinedStr)
            for n in ast.walk(j)}  # nothing inside f-strings (messages, not results)
    found = [site for site in found if id(site[0]) not in skip]
    return sorted(found, key=lambda s: (s[0].lineno, s[0].col_offset, FAMILIES.index(s[2])))


def mutants_of(function) -> tuple[list[Mutant], Skipped]:
    """The single-point mutants of an exercise function's body (after its docstring)."""
    reference = textwrap.dedent(inspect.getsource(function))
    return mutants_of_source(reference)


def mutants_of_source(reference: str) -> tuple[list[Mutant], Skipped]:
    tree = ast.parse(reference)
    definition = tree.body[0]
    body = definition.body[1:] if ast.get_docstring(definition) is not None else definition.body
    starts, skipped = _offsets(reference), Skipped()
    original = ast.dump(tree)
    mutants, seen, counts = [], set(), {}
    for node, replacement, family in _sites(body):
        start, end = _span(node, starts)
        text = "pass" if isinstance(replacement, ast.Pass) else _bracketed(replacement)
        source = reference[:start] + text + reference[end:]
        if source in seen and source != reference:
            continue  # the same program as an earlier mutant
        seen.add(source)
        try:
            compile(source, "<mutant>", "exec")
        except SyntaxError:
            skipped.not_compiling += 1
            continue
        if ast.dump(ast.parse(source)) == original:
            skipped.identical += 1
            continue
        segment = reference[start:end].strip().splitlines()
        old = segment[0].strip() + (" ..." if len(segment) > 1 else "")
        change = f"drop `{old}`" if family == "statement" else f"`{old}` -> `{' '.join(text.split())}`"
        base = f"{definition.name}: {change}"
        counts[base] = counts.get(base, 0) + 1
        key = base if counts[base] == 1 else f"{base} #{counts[base]}"
        mutants.append(Mutant(definition.name, family, key, source, reference))
    return mutants, skipped


def assignment_mutants(assignment) -> tuple[list[Mutant], Skipped]:
    """All mutants of every exercise of ``assignment``, in notebook order."""
    everything, skipped = [], Skipped()
    for exercise in assignment.exercises:
        mutants, s = mutants_of(exercise.function)
        everything += mutants
        skipped.not_compiling += s.not_compiling
        skipped.identical += s.identical
    return everything, skipped


def matching(mutants: list[Mutant], texts: list[str] | None) -> list[Mutant]:
    """The mutants whose key contains one of ``texts`` (all when there are none), in order."""
    if not texts:
        return list(mutants)
    return [m for m in mutants if any(text in m.key for text in texts)]


def sample(mutants: list[Mutant], n: int | None, seed: int) -> list[Mutant]:
    """``n`` of the mutants chosen by ``seed`` (all when n is None), kept in their order."""
    if n is None or n >= len(mutants):
        return list(mutants)
    chosen = set(random.Random(seed).sample(range(len(mutants)), n))
    return [m for i, m in enumerate(mutants) if i in chosen]


# --- The list of equivalent mutants ------------------------------------------------------


def load_equivalents(path: Path = EQUIVALENTS) -> dict[tuple[str, str], str]:
    """{(assignment, mutant key): reason} from the TOML list of equivalent mutants.

    Each entry is an ``[[equivalent]]`` table with ``assignment``, ``mutant`` (a key as this
    tool prints it) and ``reason`` (one line: why it cannot change any result).
    """
    if not Path(path).exists():
        return {}
    with open(path, "rb") as handle:
        document = tomllib.load(handle)
    found = {}
    for i, entry in enumerate(document.get("equivalent", [])):
        missing = {"assignment", "mutant", "reason"} - set(entry)
        if missing:
            raise ValueError(f"{path}: equivalent #{i + 1} lacks {sorted(missing)}")
        reason = str(entry["reason"]).strip()
        if not reason or "\n" in reason:
            raise ValueError(f"{path}: equivalent #{i + 1} needs a one-line reason")
        pair = (entry["assignment"], entry["mutant"])
        if pair in found:
            raise ValueError(f"{path}: {pair[1]!r} of {pair[0]} is listed twice")
        found[pair] = reason
    return found


# --- Grading -----------------------------------------------------------------------------


@dataclass
class Result:
    assignment: str
    mutants: list
    skipped: Skipped
    killed: list = field(default_factory=list)
    survived: list = field(default_factory=list)
    wall_seconds: float = 0.0
    cpu_seconds: float = 0.0


def _cpu() -> float:
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def grade(assignment, mutants, workdir: Path, workers: int, cell_timeout: int,
          submission_timeout: int) -> tuple[list, list]:
    """(killed, survivors) among ``mutants``, graded as one class with the two controls."""
    import nbformat

    from autograder import cli
    from autograder.grading.course import Course
    from tests.grading import submission

    course_dir, folder = workdir / "course", workdir / "submissions"
    if cli.main(["setup", str(course_dir)]) != 0 or cli.main(["release", str(course_dir), assignment.name]) != 0:
        raise RuntimeError(f"{assignment.name}: the course could not be set up")
    course = Course(course_dir)
    release = nbformat.read(course.root / "release" / assignment.name / f"{assignment.name}.ipynb",
                            as_version=4)
    students = {"reference": submission(assignment, release),
                "blank": submission(assignment, release, blank=True)}
    names = {}
    for i, mutant in enumerate(mutants):
        names[f"mutant-{i:04d}"] = mutant
        students[f"mutant-{i:04d}"] = submission(assignment, release, {mutant.function: mutant.source})
    for student, notebook in students.items():
        target = folder / student / assignment.name
        target.mkdir(parents=True)
        nbformat.write(notebook, target / f"{assignment.name}.ipynb")
    cli.main(["grade", str(course.root), assignment.name, str(folder), "--workers", str(workers),
              "--cell-timeout", str(cell_timeout), "--submission-timeout", str(submission_timeout)])
    points = {t.grade_id: float(t.points) for t in assignment.tests}

    def lost(student):
        scores = course.cell_scores(assignment.name, student)
        return sorted(cell for cell, p in points.items() if scores.get(cell, 0.0) < p)

    if lost("reference"):
        raise RuntimeError(f"{assignment.name}: the reference lost {lost('reference')}; the run is void")
    if set(lost("blank")) != set(points):
        raise RuntimeError(f"{assignment.name}: the blank release kept points; the run is void")
    killed, survived = [], []
    for student, mutant in names.items():
        cells = lost(student)
        (killed if cells else survived).append((mutant, cells))
    return killed, survived


def run(assignment, args, equivalents) -> Result:
    mutants, skipped = assignment_mutants(assignment)
    chosen = sample(matching(mutants, args.only), args.max, args.seed)
    result = Result(assignment.name, chosen, skipped)
    wall, cpu = time.perf_counter(), _cpu()
    with tempfile.TemporaryDirectory(prefix=f"mutation-{assignment.name}-", dir=args.workdir) as work:
        result.killed, result.survived = grade(assignment, chosen, Path(work), args.workers,
                                               args.cell_timeout, args.submission_timeout)
    result.wall_seconds, result.cpu_seconds = time.perf_counter() - wall, _cpu() - cpu
    return result


# --- Reporting ---------------------------------------------------------------------------


def summary(result: Result, equivalents, total: int) -> dict:
    equivalent = [m for m, _ in result.survived if (result.assignment, m.key) in equivalents]
    gaps = [m for m, _ in result.survived if (result.assignment, m.key) not in equivalents]
    run_count = len(result.mutants)
    scored = run_count - len(equivalent)
    per_function = {}
    for mutant in result.mutants:
        row = per_function.setdefault(mutant.function, {"mutants": 0, "killed": 0, "equivalent": 0, "gaps": 0})
        row["mutants"] += 1
    for mutant, _ in result.killed:
        per_function[mutant.function]["killed"] += 1
    for mutant in equivalent:
        per_function[mutant.function]["equivalent"] += 1
    for mutant in gaps:
        per_function[mutant.function]["gaps"] += 1
    return {"assignment": result.assignment, "all_mutants": total, "mutants": run_count,
            "killed": len(result.killed), "equivalent": len(equivalent), "gaps": len(gaps),
            "score": len(result.killed) / scored if scored else 1.0,
            "raw_score": len(result.killed) / run_count if run_count else 1.0,
            "skipped_not_compiling": result.skipped.not_compiling,
            "skipped_identical": result.skipped.identical,
            "wall_seconds": round(result.wall_seconds, 1), "cpu_seconds": round(result.cpu_seconds, 1),
            "per_function": per_function,
            "gap_mutants": [{"key": m.key, "family": m.family, "diff": m.diff()} for m in gaps],
            "equivalent_mutants": [m.key for m in equivalent]}


def print_summary(s: dict) -> None:
    print(f"\n== {s['assignment']}: {s['mutants']} of {s['all_mutants']} mutants graded, "
          f"{s['killed']} killed, {s['equivalent']} equivalent, {s['gaps']} gaps: "
          f"score {s['score']:.3f} (killed / non-equivalent; {s['raw_score']:.3f} of all graded); "
          f"skipped {s['skipped_not_compiling']} not compiling, {s['skipped_identical']} identical; "
          f"{s['wall_seconds']:.0f} s wall, {s['cpu_seconds']:.0f} s CPU")
    for function, row in s["per_function"].items():
        print(f"   {function:32s} mutants {row['mutants']:4d}  killed {row['killed']:4d}  "
              f"equivalent {row['equivalent']:3d}  gaps {row['gaps']:3d}")
    for gap in s["gap_mutants"]:
        print(f"\n-- gap ({gap['family']}): {gap['key']}\n{textwrap.indent(gap['diff'], '   ')}")
    for key in s["equivalent_mutants"]:
        print(f"-- equivalent: {key}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="assignments (default: all)")
    parser.add_argument("--seed", type=int, default=0, help="which sample --max takes (default 0)")
    parser.add_argument("--max", type=int, default=None, metavar="N",
                        help="grade a sample of N mutants per assignment (default: all)")
    parser.add_argument("--only", action="append", default=None, metavar="TEXT",
                        help="grade only the mutants whose key contains TEXT (may be given several times)")
    parser.add_argument("--list", action="store_true", help="only list the mutants, grade nothing")
    parser.add_argument("--workers", type=int, default=None, help="grading workers (default: cores)")
    parser.add_argument("--cell-timeout", type=int, default=20,
                        help="CPU seconds per cell (default 20: over 3x the reference's 6 s at most; "
                             "a mutant that loops forever is killed sooner)")
    parser.add_argument("--submission-timeout", type=int, default=600)
    parser.add_argument("--workdir", type=Path, default=None, help="where the scratch courses go")
    parser.add_argument("--json", type=Path, default=None, help="also write the summaries here")
    args = parser.parse_args(argv)

    from autograder.authoring.notebooks import all_assignments

    chosen = [a for a in all_assignments() if not args.names or a.name in args.names]
    unknown = set(args.names) - {a.name for a in chosen}
    if unknown:
        parser.error(f"unknown assignments: {sorted(unknown)}")
    if args.max is not None and args.max < 1:
        parser.error("--max must be at least 1")
    equivalents = load_equivalents()
    if args.list:
        for assignment in chosen:
            mutants, skipped = assignment_mutants(assignment)
            for mutant in sample(matching(mutants, args.only), args.max, args.seed):
                print(f"{assignment.name}  [{mutant.family}]  {mutant.key}")
            print(f"{assignment.name}: {len(mutants)} mutants ({skipped.not_compiling} not compiling "
                  f"and {skipped.identical} identical skipped)")
        return 0
    if args.workers is None:
        import os
        args.workers = os.cpu_count() or 1
    summaries = []
    for assignment in chosen:
        total = len(assignment_mutants(assignment)[0])
        s = summary(run(assignment, args, equivalents), equivalents, total)
        print_summary(s)
        summaries.append(s)
    print("\nassignment      graded   all  killed  equivalent  gaps  score   wall s   CPU s")
    for s in summaries:
        print(f"{s['assignment']:14s} {s['mutants']:6d} {s['all_mutants']:5d} {s['killed']:7d} "
              f"{s['equivalent']:11d} {s['gaps']:5d}  {s['score']:.3f} {s['wall_seconds']:8.0f} "
              f"{s['cpu_seconds']:7.0f}")
    if args.json:
        args.json.write_text(json.dumps(summaries, indent=1) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
