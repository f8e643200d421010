"""Mutation testing of the safety and accuracy paths with mutmut, each module against its own tests.

Each module runs in a copy of the project under --out (so that mutmut's configuration can name only
that module and only its test files, and the checkout itself is never touched), with ../shared
linked beside the copy's mutants so that the tests find the reference data. Prints a table of
killed and surviving mutants and the score per module, lists each survivor with its diff, and writes
both to OUT/survivors.md.

mutmut rather than cosmic-ray: mutmut forks each mutant from a process that has already imported the
project and its tests and runs only the tests that reach the mutated function, where cosmic-ray starts
the test command afresh per mutant. Measured here on 2 cores: nms.py's 99 mutants in 24 s on one core
with mutmut, against about 1.9 s for one fresh pytest of its test file (over 3 minutes for the same set).

    .venv/bin/python scripts/mutate.py [--module autonomy/standoff.py ...] [--max-children 2]
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
SHARED = REPO.parent / "shared"
# What the tests import or read; everything else in the checkout stays out of the copies.
COPIED = ("autonomy", "perception", "sim", "configs", "tests")

# Each module and the test files that are its own: a mutant has to be killed there, not by some
# end-to-end test elsewhere that happens to pass through it.
MODULES: dict[str, tuple[str, ...]] = {
    # Not test_standoff_property.py: its 100 random flights take 17-30 s, which every surviving mutant of the
    # governor's 1014 would pay again; the scenario files below are where each limit is asserted.
    "autonomy/standoff.py": tuple(
        f"tests/autonomy/test_standoff{part}.py"
        for part in (
            "",
            "_config",
            "_escape",
            "_fence",
            "_geometry",
            "_harness",
            "_lookahead",
            "_memory",
            "_terrain",
            "_unknown",
            "_worked",
        )
    ),
    "autonomy/failsafe.py": ("tests/autonomy/test_failsafe.py",),
    # The terrain tests too: a DEM named in the configuration is the geotagger's ground.
    "autonomy/geotag.py": ("tests/autonomy/test_geotag.py", "tests/autonomy/test_terrain.py"),
    "autonomy/security": ("tests/autonomy/test_signing*.py",),
    # The tracker tests too: the re-identification distance and the overlap pairs are only reached through it.
    "perception/tracker/association.py": (
        "tests/perception/test_tracker_association.py",
        "tests/perception/test_tracker.py",
    ),
    "perception/detector/slicing.py": ("tests/perception/test_detector_units.py", "tests/perception/test_detector.py"),
    "perception/detector/nms.py": ("tests/perception/test_detector_units.py",),
    "perception/evaluation/hota.py": ("tests/perception/test_evaluation.py",),
}

# The governor has 1014 mutants, over an hour on 2 cores: by default one in five of them (names ending in 3 or 7),
# which keeps the whole run near half an hour; --full takes every one.
SAMPLES: dict[str, tuple[str, ...]] = {"autonomy/standoff.py": ("*__mutmut_*3", "*__mutmut_*7")}

KILLED = ("killed", "timeout", "caught by type check")


@dataclass(frozen=True)
class ModuleResult:
    module: str
    statuses: dict[str, str]  # mutant name -> mutmut's status
    diffs: dict[str, str]  # surviving mutant name -> its diff
    seconds: float
    error: str = ""  # why mutmut did not finish, if it did not
    patterns: tuple[str, ...] = ()  # the mutant-name globs of a sampled run

    @property
    def label(self) -> str:
        return f"`{self.module}` (sample {' '.join(self.patterns)})" if self.patterns else f"`{self.module}`"

    @property
    def counts(self) -> Counter:
        return Counter(self.statuses.values())

    @property
    def killed(self) -> int:
        return sum(self.counts[s] for s in KILLED)

    @property
    def survived(self) -> int:
        return len(self.statuses) - self.killed

    @property
    def score(self) -> float:
        return self.killed / len(self.statuses) if self.statuses else float("nan")


def _slug(module: str) -> str:
    return module.removesuffix(".py").replace("/", ".")


def _mutmut_config(module: str, tests: tuple[str, ...]) -> str:
    mutated = module if module.endswith(".py") else f"{module}/*"
    test_files = sorted(str(p.relative_to(REPO)) for pattern in tests for p in REPO.glob(pattern))
    return (
        "\n[tool.mutmut]\n"
        f"source_paths = {list(COPIED[:-1])!r}\n"
        f"only_mutate = [{mutated!r}]\n"
        f"pytest_add_cli_args_test_selection = {test_files!r}\n"
        "pytest_add_cli_args = ['-p', 'no:cacheprovider', '-q']\n"
    )


def _prepare(module: str, work: Path) -> None:
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for name in COPIED:
        shutil.copytree(REPO / name, work / name, ignore=ignore)
    pyproject = (REPO / "pyproject.toml").read_text(encoding="utf-8")
    (work / "pyproject.toml").write_text(pyproject + _mutmut_config(module, MODULES[module]), encoding="utf-8")
    # The tests look for ../shared beside their own checkout, which inside mutmut is WORK/mutants.
    if SHARED.exists():
        (work / "shared").symlink_to(SHARED)


class MutmutFailed(Exception):
    pass


def _mutmut(work: Path, *args: str) -> str:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    done = subprocess.run(
        [sys.executable, "-m", "mutmut", *args], cwd=work, env=env, capture_output=True, text=True, check=False
    )
    if done.returncode != 0:
        log = work / "mutmut-failure.log"
        log.write_text(done.stdout + done.stderr, encoding="utf-8")
        raise MutmutFailed(f"`mutmut {' '.join(args)}` exited {done.returncode}, output in {log}")
    return done.stdout


def run_module(module: str, out: Path, max_children: int, patterns: tuple[str, ...] = ()) -> ModuleResult:
    """mutmut over ``module``; with ``patterns`` (mutant-name globs) only the mutants they match."""
    work = out / _slug(module)
    _prepare(module, work)
    start = time.monotonic()
    try:
        _mutmut(work, "run", "--max-children", str(max_children), *patterns)
    except MutmutFailed as failure:
        # One module's failure (say its tests fail unmutated) must not lose the others' results.
        return ModuleResult(module, {}, {}, time.monotonic() - start, str(failure), patterns)
    seconds = time.monotonic() - start
    statuses = {}
    for line in _mutmut(work, "results", "--all", "true").splitlines():
        name, sep, status = line.strip().rpartition(": ")
        if sep and status != "not checked":  # left out by the patterns
            statuses[name] = status
    diffs = {name: _mutmut(work, "show", name) for name, status in statuses.items() if status not in KILLED}
    return ModuleResult(module, statuses, diffs, seconds, patterns=patterns)


def report(results: list[ModuleResult]) -> str:
    lines = [
        "| module | mutants | killed | survived | score | minutes |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for r in results:
        if r.error:
            lines.append(f"| {r.label} | failed: {r.error} | | | | {r.seconds / 60:.1f} |")
            continue
        lines.append(
            f"| {r.label} | {len(r.statuses)} | {r.killed} | {r.survived} | {r.score:.1%} | {r.seconds / 60:.1f} |"
        )
    for r in results:
        if r.diffs:
            lines += ["", f"## Survivors in `{r.module}`"]
            for name, diff in r.diffs.items():
                lines += ["", f"{name} ({r.statuses[name]})", "```diff", diff.strip(), "```"]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--module", action="append", choices=sorted(MODULES), help="only this module (repeatable)")
    parser.add_argument("--max-children", type=int, default=os.cpu_count() or 1, help="mutants tested at once")
    parser.add_argument("--out", type=Path, default=REPO / "runs/mutate")
    parser.add_argument("--full", action="store_true", help="every mutant, also of the modules sampled by default")
    parser.add_argument(
        "--mutants",
        action="append",
        default=[],
        metavar="GLOB",
        help="only the mutants whose names match (repeatable): '*__mutmut_*3' takes about one in ten, a sample "
        "for a module whose whole run is too long",
    )
    args = parser.parse_args(argv)
    modules = args.module or list(MODULES)
    results = []
    for number, module in enumerate(modules, 1):
        print(f"[{number}/{len(modules)}] {module}: mutating against {', '.join(MODULES[module])}", file=sys.stderr)
        patterns = tuple(args.mutants) or (() if args.full else SAMPLES.get(module, ()))
        if patterns:
            print(
                f"[{number}/{len(modules)}] {module}: only the mutants matching {' '.join(patterns)}", file=sys.stderr
            )
        result = run_module(module, args.out, args.max_children, patterns)
        outcome = result.error or f"{result.killed} of {len(result.statuses)} killed"
        print(f"[{number}/{len(modules)}] {module}: {outcome} in {result.seconds / 60:.1f} min", file=sys.stderr)
        results.append(result)
    text = report(results)
    (args.out / "survivors.md").write_text(text, encoding="utf-8")
    print(text, end="")
    print(f"written to {args.out / 'survivors.md'}")
    return 1 if any(r.error for r in results) else 0


if __name__ == "__main__":
    raise SystemExit(main())
