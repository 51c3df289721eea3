"""Mutation testing of the friction laws' steps with cosmic-ray: select, then summarise.

mutmut leaves every decorated function alone, and the laws' per-substep functions are
``register_jitable`` (plain Python in the reference engine, inlined by numba into the kernel).
cosmic-ray rewrites the module file itself, so the mutated step is what the tests run.
`make mutants` runs it after mutmut (tools/cosmic-ray.toml; docs/testing.md, mutation testing).

    python tools/cosmic_ray_laws.py select SESSION --shard K/N   # after `cosmic-ray init`
    python tools/cosmic_ray_laws.py summary SESSION...           # after `cosmic-ray exec`
    python tools/cosmic_ray_laws.py recheck CONFIG SESSION       # in the session's tree copy
    python tools/cosmic_ray_laws.py test                         # the test command, in a tree copy

``test`` runs the laws' tests in two steps, stopping at the first failure: first the tests of
``tests/model/test_friction_laws.py`` that need no fixture, without the suite's conftest (whose
imports, of the whole package, scipy.stats and hypothesis, take twice as long as the tests); then
the rest with it. Most mutants die in the first step.

``recheck`` runs each survivor of the session again, against the tests as they are now (copy
them into the tree copy first), and records the new result: how a test written for a survivor
is checked without running every mutant again.

``select`` marks as skipped every mutation outside a ``register_jitable`` function (the rest of
the law modules is the laws' configuration classes, outside this scope),
every operator outside :data:`KEPT` (a float never meets ``<<``, ``~`` or ``%``), and every
mutation not in shard K of N, so that N copies of the tree run side by side.
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from collections import Counter
from functools import cache
from pathlib import Path

from cosmic_ray.config import load_config
from cosmic_ray.mutating import mutate_and_test
from cosmic_ray.work_db import WorkDB, use_db
from cosmic_ray.work_item import TestOutcome, WorkerOutcome, WorkResult

# Arithmetic swapped among + - * / (and ** replaced by each of them), every comparison, numbers, signs and
# the boolean operators. Left out: bitwise, shift, floor-division and modulo replacements, and
# unary ~ and `not` for a minus (meaningless or a TypeError on a float), and RemoveDecorator
# (without register_jitable the step is the same Python function).
KEPT = re.compile(
    r"core/(ReplaceBinaryOperator_(Add|Sub|Mul|Div|Pow)_(Add|Sub|Mul|Div)$"
    r"|NumberReplacer|ReplaceComparisonOperator_|ReplaceUnaryOperator_Delete_(USub|Not)$"
    r"|AddNot|ReplaceTrueWithFalse|ReplaceFalseWithTrue|ReplaceAndWithOr|ReplaceOrWithAnd)"
)

LAWS = "tests/model/test_friction_laws.py"
REGISTRY = "tests/model/test_friction_registry.py"
#: The laws' tests that use the suite's fixtures, run in the second step with its conftest.
WITH_FIXTURES = (f"{LAWS}::test_relative_rate_rows_and_the_bearing_rate_gain",
                 f"{LAWS}::test_bearing_rate_responds_to_torque_as_one_over_j")
#: The registry's test that compiles a second kernel with a toy law (tools/cosmic-ray.toml says why not).
LEFT_OUT = (f"{REGISTRY}::test_a_law_added_to_the_built_in_entries_runs_in_the_compiled_kernel",)
PYTEST = (sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider")


def run_tests() -> int:
    """The test command: 0 when every law test passes, else the first failing step's exit code."""
    first = [*PYTEST, "--noconftest", LAWS, *(f"--deselect={t}" for t in WITH_FIXTURES)]
    second = [*PYTEST, *WITH_FIXTURES, REGISTRY, *(f"--deselect={t}" for t in LEFT_OUT)]
    for step in (first, second):
        code = subprocess.call(step)
        if code != 0:
            return code
    return 0


@cache
def jitable_lines(path: str) -> tuple[tuple[int, int], ...]:
    """The first and last lines of each ``register_jitable`` function in ``path``."""
    tree = ast.parse(Path(path).read_text(encoding="utf-8"))
    return tuple(
        (node.lineno, node.end_lineno or node.lineno)
        for node in ast.walk(tree)
        if isinstance(node, ast.FunctionDef)
        and any(isinstance(d, ast.Name) and d.id == "register_jitable" for d in node.decorator_list)
    )


def selected(path: str, operator: str, line: int) -> bool:
    return bool(KEPT.match(operator)) and any(a <= line <= b for a, b in jitable_lines(path))


def select(db: WorkDB, shard: int, shards: int) -> int:
    """Skip what is not selected; returns how many mutations stay to run in this shard."""
    skip, kept = [], 0
    # Sorted by place, not job id (a fresh uuid in each copy's session), so that the N shards,
    # each selected in its own copy, are a partition of the same list.
    items = sorted(db.pending_work_items, key=lambda i: (str(i.mutations[0].module_path), i.mutations[0].start_pos,
                                                         i.mutations[0].operator_name, i.mutations[0].occurrence))
    for item in items:
        mutation = item.mutations[0]
        if not selected(str(mutation.module_path), mutation.operator_name, mutation.start_pos[0]):
            skip.append(item.job_id)
            continue
        if kept % shards != shard:
            skip.append(item.job_id)
        kept += 1
    db.set_multiple_results(skip, WorkResult(output="not selected", worker_outcome=WorkerOutcome.SKIPPED))
    return kept // shards + (1 if shard < kept % shards else 0)


def summary(paths: list[str]) -> int:
    """Per-module killed and survived over the sessions; the survivors' diffs."""
    count: dict[str, Counter[str]] = {}
    survivors = []
    for path in paths:
        with use_db(path, WorkDB.Mode.open) as db:
            for item, result in db.completed_work_items:
                if result.worker_outcome == WorkerOutcome.SKIPPED:
                    continue
                mutation = item.mutations[0]
                module = Path(mutation.module_path).name
                if result.worker_outcome != WorkerOutcome.NORMAL:
                    verdict = "not run"  # cosmic-ray could not make or run the mutant
                elif result.test_outcome == TestOutcome.SURVIVED:
                    verdict = "survived"
                else:
                    verdict = "timeout" if result.output == "timeout" else "killed"
                count.setdefault(module, Counter())[verdict] += 1
                if verdict == "survived":
                    survivors.append(f"  {module}:{mutation.start_pos[0]} {mutation.operator_name} #{mutation.occurrence}"
                                     f"\n{_indent(result.diff)}")
    if not count:
        print("no cosmic-ray results; run `make mutants` first", file=sys.stderr)
        return 1
    print(f"{'friction law module':<22} {'mutants':>7} {'killed':>7} {'survived':>8} {'timeout':>7} {'not run':>7} {'score':>6}")
    for module, c in sorted(count.items()):
        tested = c["killed"] + c["survived"] + c["timeout"]
        score = f"{100.0 * (c['killed'] + c['timeout']) / tested:5.1f}%" if tested else "    -"
        print(f"{module:<22} {sum(c.values()):>7} {c['killed']:>7} {c['survived']:>8} {c['timeout']:>7} {c['not run']:>7} {score:>6}")
    print("score: (killed + timeout) / (killed + survived + timeout)")
    if survivors:
        print("\nsurvivors:")
        print("\n".join(survivors))
    return 0


def recheck(config: str, path: str) -> int:
    """Run the session's survivors again with the tests in the current directory; how many still survive."""
    cfg = load_config(config)
    left = 0
    with use_db(path, WorkDB.Mode.open) as db:
        for item, result in db.completed_work_items:
            if result.worker_outcome == WorkerOutcome.NORMAL and result.test_outcome == TestOutcome.SURVIVED:
                again = mutate_and_test(item.mutations, cfg.test_command, cfg.timeout)
                db.set_result(item.job_id, again)
                left += again.test_outcome == TestOutcome.SURVIVED
    return left


def _indent(diff: str | None) -> str:
    return "\n".join("      " + line for line in (diff or "").splitlines() if line and line[0] in "+-@")


def main(argv: list[str]) -> int:
    if len(argv) >= 2 and argv[0] == "select":
        shard, shards = 0, 1
        if len(argv) == 4 and argv[2] == "--shard":
            k, n = argv[3].split("/")
            shard, shards = int(k), int(n)
        with use_db(argv[1], WorkDB.Mode.open) as db:
            print(f"cosmic-ray: {select(db, shard, shards)} mutants of the friction laws' steps in shard {shard}/{shards}")
        return 0
    if len(argv) >= 2 and argv[0] == "summary":
        return summary(argv[1:])
    if len(argv) == 3 and argv[0] == "recheck":
        print(f"cosmic-ray: {recheck(argv[1], argv[2])} survivors of {argv[2]} survive the tests as they are now")
        return 0
    if argv == ["test"]:
        return run_tests()
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
