"""Mutation testing of ioda with mutmut 3, one target at a time, in a scratch copy.

    .venv/bin/pip install "mutmut>=3.10,<4"
    .venv/bin/python tools/mutation.py step controller cache pour_error stats
    .venv/bin/python tools/mutation.py core plugins report      # per package (hours)
    nice -n 19 .venv/bin/python tools/mutation.py report --sample 200 --seed 0 --children 1
    nice -n 19 .venv/bin/python tools/mutation.py report --sample 200 --seed 0 --children 1 --resume

Each target is run in its own copy of the working tree under ``--workdir`` (the files git
tracks or would track; nothing is written into the checkout), with a generated
``setup.cfg`` ``[mutmut]`` section: which files to mutate and which tests kill their
mutants. mutmut runs only the tests that reach a mutated function. The result of each
target (killed, survived, no tests, timeout, per file and in all) is printed and
written to ``<workdir>/<target>.json``, with the names of the surviving mutants; see one
with ``cd <workdir>/<target> && mutmut show <name>``.

``--sample N --seed S`` estimates a target's survival rate from a seeded random sample of
N of its mutants: mutmut generates every mutant and collects which tests reach which
function (``mutmut run`` with a name that matches no mutant stops right there), the
sample is drawn from the sorted list of all mutant names (``mutmut results --all true``),
and only those are run (``mutmut run NAME...``). The result goes to
``<workdir>/<target>-sample.json`` (the run in ``<workdir>/<target>-sample``) with the
population size and a 95% Wilson interval for the survival rate. ``--resume`` keeps that
run, refreshes the target's test files (and tests/conftest.py) from the checkout and runs
again the sampled mutants that survived or whose verdicts mutmut reset because their tests
changed.

A mutant is an equivalent one where no input can tell it from the original (a default
every caller passes anyway, a second validation of validated input); each is matched by
an `EQUIVALENT` rule with its reason. docs/safety.md lists the equivalents and the
survivors that remain, and why.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import re
import shutil
import subprocess
import sys
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CORE_TESTS = ["tests/test_step.py", "tests/test_build.py", "tests/test_fitted_quantities.py",
              "tests/test_cache.py", "tests/test_controller.py", "tests/test_wrapper.py",
              "tests/test_partition.py", "tests/test_history.py", "tests/test_episode.py",
              "tests/test_expectation.py", "tests/test_plugin_params.py", "tests/test_registry.py",
              "tests/test_policy_files.py", "tests/test_hull_tree.py",
              "tests/test_public_plugins.py", "tests/test_entry_points.py", "tests/test_minari.py",
              "tests/test_detection.py", "tests/test_sklearn_compat.py",
              "tests/test_plugin_contracts.py", "tests/test_properties_step.py",
              "tests/test_properties_partition.py", "tests/test_properties_results.py",
              "tests/reference/test_ref_searches.py", "tests/test_files.py",
              "tests/reliability/test_findings_results.py", "tests/reliability/test_findings_cache.py",
              "tests/reliability/test_messages_validation.py"]
PLUGIN_TESTS = ["tests/test_plugin_contracts.py", "tests/test_plugin_params.py",
                "tests/test_fitted_quantities.py",
                "tests/test_pyod_adapter.py", "tests/test_deep_svdd.py",
                "tests/test_learned_metric.py", "tests/test_faiss.py", "tests/test_mahalanobis.py",
                "tests/test_step.py", "tests/test_build.py", "tests/test_cache.py",
                "tests/test_hull_tree.py", "tests/test_detector_kernels.py",
                "tests/test_sklearn_compat.py", "tests/test_public_plugins.py",
                "tests/reference/test_ref_detectors.py", "tests/reference/test_ref_metrics.py",
                "tests/reference/test_ref_searches.py", "tests/test_properties_step.py",
                "tests/test_monitors.py", "tests/reliability/test_findings_constant_history.py",
                "tests/test_metric_messages.py"]
STATS_TESTS = ["tests/test_stats.py", "tests/test_report.py"]

# target: (files to mutate, tests that must kill their mutants, only mutants of these functions)
TARGETS: dict[str, tuple[list[str], list[str], list[str] | None]] = {
    "step": (["ioda/core/step.py"],
             ["tests/test_step.py", "tests/test_build.py", "tests/test_fitted_quantities.py",
              "tests/test_public_plugins.py", "tests/test_hull_tree.py"], None),
    "controller": (["ioda/core/controller.py"],
                   ["tests/test_controller.py", "tests/test_wrapper.py"], None),
    "cache": (["ioda/core/cache.py"], ["tests/test_cache.py"], None),
    "pour_error": (["ioda/tasks/pour/beads.py"], ["tests/tasks/test_pour_measures.py"], ["pour_error"]),
    "stats": (["ioda/stats/ttest.py", "ioda/stats/intervals.py", "ioda/stats/pearson.py"],
              STATS_TESTS, None),
    "core": (["ioda/core/*"], CORE_TESTS, None),
    "plugins": (["ioda/plugins/*"], PLUGIN_TESTS, None),
    "report": (["ioda/report/*"],
               ["tests/test_report.py", "tests/test_leaderboard.py"],
               None),
}

KILLED = {"killed", "timeout", "segfault"}  # mutmut's names: a test failed, hung or crashed

# Equivalent mutants: no input tells them from the original. Each rule is (target, the line
# removed, the line added, both regular expressions, why it is harmless); a survivor whose
# diff matches is counted as equivalent, not as surviving. docs/safety.md lists them.
EQUIVALENT: list[tuple[str, str, str, str]] = [
    ("step", r"check_input=False\)", r"check_input=(None|True)\)|, \)$",
     "the step validated the state already; validating it again gives the same answer"),
    ("step", r"_unchecked = takes_check_input\(", r"_unchecked = (None|takes_check_input\(None\))",
     "a falsy flag makes the step call the plain, validating signature: same answer"),
    ("step", r"X\[ood\], 1\)", r"X\[ood\], 2\)",
     "asking for 2 neighbours and reading the first is asking for the nearest"),
    ("step", r"X if n_ood == len\(X\) else X\[ood\]", r"\(n_ood == len\(X\)\) and False",
     "when every row is OOD, X[ood] is a copy of X: the same states are queried"),
    ("step", r"search\.query\(probe, 1\)", r"search\.query\(probe, \)",
     "k defaults to 1"),
    ("step", r"np\.empty\(n, dtype=np\.float64\)", r"np\.empty\(n, (dtype=None)?\)",
     "numpy's default dtype is float64"),
    ("step", r"distance\.fill\(np\.nan\)", r"distance\.fill\(None\)",
     "None fills a float array with NaN"),
    ("step", r"self\._k = int\(detector\.k\) if self\.detector_shares_search else 1",
     r"else 2$", "_k is read only when the detector shares the search"),
    ("controller", r"\.astype\(dtype, copy=False\)", r"\.astype\(dtype, (copy=(None|True))?\)",
     "a copy of a row of a fresh array: the same values either way"),
    ("cache", r"get_params\(deep=False\)", r"get_params\(deep=(None|True)\)",
     "no plugin parameter is an estimator: deep and shallow parameters are the same"),
    ("stats", r"math\.copysign\(math\.inf, a\[0\] - b\[0\]\)", r"a\[1\]|b\[1\]",
     "both groups are constant there: a[1] is a[0] and b[1] is b[0]"),
    ("stats", r"Comparison\(float\(a\[0\]\), float\(b\[0\]\)", r"a\[1\]|b\[1\]",
     "both groups are constant there: a[1] is a[0] and b[1] is b[0]"),
    ("stats", r'simplefilter\("ignore", RuntimeWarning\)', r'simplefilter\("ignore", \)',
     "scipy's t-test warns only with RuntimeWarnings, silenced either way"),
    ("stats", r"limit=200\)", r"(limit=201|np\.inf, )\)$",
     "the JZS integral converges in well under 50 subdivisions (checked up to t = 100, n = 1e4)"),
    ("core", r"key = artefact_key\(kind, obj\.name, key_params\(obj\), history_key",
     r"artefact_key\(None, obj\.name",
     "the entry lives at path(kind, name, key): the kind is in the path already, and the "
     "metric's key (a search's parent) stays unique per metric"),
    ("core", r"\.reshape\(-1\)", r"\.reshape\(-2\)",
     "numpy (2.4) reads any negative size as the one unknown dimension"),
    ("core", r'float\("nan"\)', r'float\("NAN"\)', 'float("NAN") is NaN'),
    ("core", r'np\.errstate\(over="ignore", invalid="ignore"\)', r'invalid=None\)',
     "the embedding is finite, so max - min and span**p can overflow but not be invalid; at "
     "most a RuntimeWarning differs, the answer and the error are the same"),
    ("plugins", r"check_input=False\)", r"check_input=(None|True)\)",
     "the detector validated the states already; validating them again gives the same answer"),
    ("plugins", r"np\.array\(axes, dtype=np\.intp\)", r"np\.array\(axes, \)",
     "the axes are checked ints: numpy makes them int64, intp on the 64-bit platforms we run"),
    ("plugins", r"self\._use\(X, create", r"self\._use\(None, create",
     "KNN._use does not read X"),
    ("plugins", r"np\.frexp\(top\)\[1\]\)\) if outside else 1\.0", r"if outside else 2\.0$",
     "a power-of-two scale is exact: states divided and distances multiplied by 2 round "
     "nothing (unless a state is within a factor 2 of float32's smallest normal, 1e-38)"),
    ("plugins", r"np\.frexp\(top\)\[1\]\)\) if outside else 1\.0", r"if \(outside\) or True else 1\.0$",
     "a power-of-two scale is exact: states divided and distances multiplied by it round "
     "nothing (unless a state is within a factor 2 of float32's smallest normal, 1e-38)"),
    ("plugins", r"cKDTree\(E, leafsize=self\.leafsize, balanced_tree=False",
     r"cKDTree\(E, leafsize=self\.leafsize, (balanced_tree=(None|True), )?compact_nodes",
     "balanced_tree chooses how cKDTree splits (median or midpoint), not what an exact query "
     "returns: the same k nearest distances"),
    ("plugins", r"for W, bb in zip\(weights, biases, strict=True\)",
     r"zip\(weights, biases, (strict=(None|False))?\)",
     "load found weight_i and bias_i for the same n indices: the two lists have equal length"),
    ("report", r'"positive_"\)\) or c == "flagged_fraction"\]', r".",
     "runs_of: a detection column gets the job's first value whether it is aggregated with "
     "'first' or kept as a run-level column with .first()"),
    ("report", r"return _f\(mean, digits\) if math\.isnan\(half\)", r"return _f\(mean, \) if",
     "no caller of _ci passes digits: the default is the value passed"),
    ("report", r"groupby\(keys, dropna=False\)", r"groupby\(keys, dropna=None\)",
     "pandas treats dropna=None as False (checked with pandas 3.1)"),
]


def snapshot(dest: Path) -> None:
    """Copy the working tree (tracked and untracked-but-not-ignored files) to `dest`."""
    if dest.exists():
        shutil.rmtree(dest)
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT,
                           capture_output=True, check=True).stdout.split(b"\0")
    for name in filter(None, (f.decode() for f in files)):
        if name.startswith(("outputs/", "site/", "examples/", "mutants/")):
            continue
        src = ROOT / name
        if src.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name)


def drop_pyproject_section(here: Path) -> None:
    """mutmut reads `[tool.mutmut]` from pyproject.toml before setup.cfg: drop it in the copy."""
    path = here / "pyproject.toml"
    if not path.exists():
        return
    kept, skipping = [], False
    for line in path.read_text().splitlines(keepends=True):
        if line.strip().startswith("["):
            skipping = line.strip().startswith("[tool.mutmut")
        if not skipping:
            kept.append(line)
    path.write_text("".join(kept))


def config(mutate: list[str], tests: list[str], deselect: list[str] = ()) -> str:
    lines = ["[mutmut]", "source_paths = ioda", "only_mutate ="]
    lines += [f"    {m}" for m in mutate]
    lines += ["pytest_add_cli_args_test_selection ="] + [f"    {t}" for t in tests]
    lines += ["pytest_add_cli_args =", "    -p", "    no:cacheprovider", "    -q"]
    lines += [f"    --deselect={d}" for d in deselect]
    lines += ["use_git_change_detection = false", "process_isolation = forkserver", ""]
    return "\n".join(lines)


DESELECT: list[str] = []  # set by --deselect: tests that fail on the unmutated tree


def prepare(here: Path, mutate: list[str], tests: list[str]) -> list[str]:
    """Snapshot the tree into `here` and write its mutmut config; return the tests that exist."""
    snapshot(here)
    tests = [t for t in tests if (here / t).exists()]
    drop_pyproject_section(here)
    (here / "setup.cfg").write_text(config(mutate, tests, DESELECT))
    return tests


def mutmut_env() -> tuple[str, dict[str, str]]:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"), "OMP_NUM_THREADS": "1"}
    return str(Path(sys.executable).parent / "mutmut"), env


def statuses(here: Path, functions: list[str] | None) -> dict[str, str]:
    """Every mutant of the run in `here` and its mutmut status ("not checked" if not run)."""
    mutmut, env = mutmut_env()
    listing = subprocess.run([mutmut, "results", "--all", "true"], cwd=here, env=env,
                             capture_output=True, text=True, check=False).stdout
    status: dict[str, str] = {}
    for line in listing.splitlines():
        name, _, state = line.strip().rpartition(": ")
        if name and "__mutmut_" in name:
            status[name] = state.strip()
    if functions:
        status = {n: s for n, s in status.items()
                  if any(f"x_{f}__mutmut_" in n for f in functions)}
    return status


def summarise(target: str, here: Path, status: dict[str, str], tests: list[str]) -> dict:
    """Classify survivors (EQUIVALENT rules) and count, per module and in all."""
    mutate, _, functions = TARGETS[target]
    mutmut, env = mutmut_env()
    by_file: dict[str, Counter] = {}
    for name, state in status.items():
        module = name.rsplit(".", 1)[0]  # ioda.core.step.x_f__mutmut_1, ...xǁIODAǁimagine__mutmut_2
        by_file.setdefault(module, Counter())[state] += 1
    equivalent: dict[str, str] = {}
    for name in [n for n, st in status.items() if st == "survived"]:
        diff = subprocess.run([mutmut, "show", name], cwd=here, env=env, capture_output=True,
                              text=True, check=False).stdout.splitlines()
        removed = [line[1:] for line in diff if line.startswith("-") and not line.startswith("---")]
        added = [line[1:] for line in diff if line.startswith("+") and not line.startswith("+++")]
        for rule_target, old, new, why in EQUIVALENT:
            if rule_target == target and any(re.search(old, line) for line in removed) and \
                    any(re.search(new, line.rstrip()) for line in added):
                status[name], equivalent[name] = "equivalent", why
                by_file[name.rsplit(".", 1)[0]].update({"survived": -1, "equivalent": 1})
                break
    total = Counter(status.values())
    tested = sum(total.values()) - total.get("no tests", 0) - total.get("skipped", 0) \
        - total.get("equivalent", 0)
    killed = sum(total.get(k, 0) for k in KILLED)
    return {
        "target": target, "mutate": mutate, "tests": tests, "functions": functions,
        "counts": dict(total),
        "by_module": {m: {k: v for k, v in c.items() if v} for m, c in sorted(by_file.items())},
        "tested": tested, "killed": killed,
        "survival_rate": (tested - killed) / tested if tested else None,
        "survivors": sorted(n for n, s in status.items() if s == "survived"),
        "equivalent": dict(sorted(equivalent.items())),
        "command": f".venv/bin/python tools/mutation.py {target}",
    }


def run(target: str, workdir: Path, children: int, again: bool = True) -> dict:
    """Run every mutant of `target` (or, with `again=False`, summarise the last run)."""
    mutate, tests, functions = TARGETS[target]
    here = workdir / target
    mutmut, env = mutmut_env()
    if again:
        tests = prepare(here, mutate, tests)
        with open(here / "run.log", "w") as log:
            subprocess.run([mutmut, "run", "--max-children", str(children)], cwd=here, env=env,
                           stdout=log, stderr=subprocess.STDOUT, check=False)
    result = summarise(target, here, statuses(here, functions), tests)
    (workdir / f"{target}.json").write_text(json.dumps(result, indent=2))
    return result


def wilson(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """95% Wilson score interval for a binomial proportion k / n."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def draw(population: list[str], size: int, seed: int) -> list[str]:
    """A seeded simple random sample (without replacement) of the sorted mutant names.

    The first `size` of a seeded shuffle: a larger sample with the same seed contains the
    smaller one, so `--resume` can grow a sample without rerunning what it has.
    """
    names = sorted(population)
    random.Random(seed).shuffle(names)
    return sorted(names[:size])


def estimated_seconds(here: Path, names: list[str]) -> float:
    """mutmut's own estimate: the summed durations of the tests that reach each mutant."""
    stats = json.loads((here / "mutants" / "mutmut-stats.json").read_text())
    tests_by, duration = stats["tests_by_mangled_function_name"], stats["duration_by_test"]
    return sum(duration.get(t, 0.0) for n in names
               for t in tests_by.get(n.replace("__init__.", "").partition("__mutmut_")[0], []))


def run_sample(target: str, workdir: Path, children: int, size: int, seed: int,
               again: bool = True, resume: bool = False) -> dict:
    """Run a seeded random sample of `size` of the mutants of `target`, and estimate its rate.

    With `resume`, the mutants and test stats of the last sampled run are kept, the
    target's test files and tests/conftest.py are refreshed from the checkout (mutmut
    collects the stats of new or changed tests), and only the sampled mutants not yet
    checked or surviving are run: a grown sample, or the survivors again against new tests.
    """
    mutate, tests, functions = TARGETS[target]
    here = workdir / f"{target}-sample"
    mutmut, env = mutmut_env()
    if resume:
        if not (here / "mutants" / "mutmut-stats.json").exists():
            raise SystemExit(f"{target}: nothing to resume in {here}")
        tests = [t for t in tests if (ROOT / t).exists()]
        for name in [*tests, "tests/conftest.py"]:
            (here / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, here / name)
        (here / "setup.cfg").write_text(config(mutate, tests, DESELECT))
    elif again:
        tests = prepare(here, mutate, tests)
        # generate every mutant and collect the test stats; a name matching no mutant stops
        # mutmut right after (an AssertionError in mutmut's log, expected)
        with open(here / "generate.log", "w") as log:
            subprocess.run([mutmut, "run", "--max-children", str(children), "__ioda_no_mutant__"],
                           cwd=here, env=env, stdout=log, stderr=subprocess.STDOUT, check=False)
        if not (here / "mutants" / "mutmut-stats.json").exists():
            raise SystemExit(f"{target}: mutmut did not generate mutants, see {here}/generate.log")
    population = statuses(here, functions)
    if not population:
        raise SystemExit(f"{target}: no mutants listed in {here}")
    sample = draw(list(population), size, seed)
    todo = [n for n in sample if not resume or population[n] in ("not checked", "survived")]
    if (again or resume) and todo:
        print(f"{target}: {len(sample)} of {len(population)} mutants (seed {seed}), running "
              f"{len(todo)}; tests reaching them take {estimated_seconds(here, todo):.0f} s by "
              "mutmut's stats", flush=True)
        with open(here / "run.log", "a" if resume else "w") as log:
            subprocess.run([mutmut, "run", "--max-children", str(children), *todo], cwd=here,
                           env=env, stdout=log, stderr=subprocess.STDOUT, check=False)
        # mutmut resets the verdicts of functions that changed tests cover; run those again
        again_todo = [n for n, st in statuses(here, functions).items()
                      if n in set(sample) and st == "not checked"]
        if again_todo:
            with open(here / "run.log", "a") as log:
                subprocess.run([mutmut, "run", "--max-children", str(children), *again_todo],
                               cwd=here, env=env, stdout=log, stderr=subprocess.STDOUT,
                               check=False)
    status = {n: s for n, s in statuses(here, functions).items() if n in set(sample)}
    unchecked = sorted(n for n, st in status.items() if st == "not checked")
    if unchecked:
        raise SystemExit(f"{target}: {len(unchecked)} sampled mutants were not run, e.g. "
                         f"{unchecked[0]}; run again with --resume")
    result = summarise(target, here, status, tests)
    c = result["counts"]
    not_killed = result["tested"] - result["killed"]
    with_untested = not_killed + c.get("no tests", 0)
    result.update({
        "command": f".venv/bin/python tools/mutation.py {target} --sample {size} --seed {seed}"
                   + "".join(f" --deselect '{d}'" for d in DESELECT),
        "population": len(population),
        "population_by_module": dict(sorted(Counter(n.rsplit(".", 1)[0] for n in population).items())),
        "sample_size": len(sample), "seed": seed, "sample": sample,
        "survival_ci95": wilson(not_killed, result["tested"]),
        # a mutant no selected test reaches is not killed either: the rate counting those
        "not_killed_rate": with_untested / (result["tested"] + c.get("no tests", 0))
        if result["tested"] + c.get("no tests", 0) else None,
        "not_killed_ci95": wilson(with_untested, result["tested"] + c.get("no tests", 0)),
        "estimated_test_seconds": estimated_seconds(here, sample),
    })
    (workdir / f"{target}-sample.json").write_text(json.dumps(result, indent=2))
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("targets", nargs="+", choices=sorted(TARGETS))
    parser.add_argument("--workdir", type=Path, default=Path("/tmp/ioda-mutation"))
    parser.add_argument("--children", type=int, default=2, help="mutants run in parallel")
    parser.add_argument("--no-run", action="store_true",
                        help="only summarise the last run of each target in --workdir")
    parser.add_argument("--sample", type=int, metavar="N",
                        help="run a random sample of N mutants per target and estimate the rate")
    parser.add_argument("--seed", type=int, default=0, help="seed of --sample")
    parser.add_argument("--deselect", action="append", default=[], metavar="NODEID",
                        help="leave out a test that fails on the unmutated tree (mutmut "
                             "needs a green selection); repeat for several")
    parser.add_argument("--resume", action="store_true",
                        help="with --sample: keep the last sampled run, refresh the "
                             "target's test files, run what is not yet killed")
    args = parser.parse_args(argv)
    DESELECT[:] = args.deselect
    args.workdir.mkdir(parents=True, exist_ok=True)
    failed = 0
    print(f"{'target':<12} {'mutants':>8} {'killed':>7} {'equivalent':>10} {'survived':>9} "
          f"{'no tests':>9} {'survival':>9}")
    for target in args.targets:
        if args.sample:
            r = run_sample(target, args.workdir, args.children, args.sample, args.seed,
                           again=not args.no_run, resume=args.resume)
        else:
            r = run(target, args.workdir, args.children, again=not args.no_run)
        c = r["counts"]
        rate = "-" if r["survival_rate"] is None else f"{r['survival_rate']:.1%}"
        print(f"{target:<12} {sum(c.values()):>8} {r['killed']:>7} {c.get('equivalent', 0):>10} "
              f"{c.get('survived', 0):>9} {c.get('no tests', 0):>9} {rate:>9}")
        if args.sample:
            lo, hi = r["survival_ci95"]
            rate = "-" if r["not_killed_rate"] is None else f"{r['not_killed_rate']:.1%}"
            print(f"    sample of {r['sample_size']} from {r['population']} mutants (seed "
                  f"{r['seed']}): survival 95% CI {lo:.1%} to {hi:.1%}; with the no-tests "
                  f"mutants counted as surviving {rate}")
        for name in r["survivors"]:
            print(f"    survived: {name}")
        failed += bool(r["survivors"])
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
