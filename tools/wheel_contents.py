"""Check that a built wheel holds every file of the `ioda` package a run needs.

The package's files are its modules and the package data `pyproject.toml` declares
(configs, MuJoCo models, shipped policies and histories); a wheel that lacks one installs
and imports, then fails at the first run that needs it. Run by `make check-wheel`:

    python tools/wheel_contents.py dist/ioda_control-0.1.0-py3-none-any.whl
"""

from __future__ import annotations

import argparse
import fnmatch
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE_DATA = ("*.yaml", "*.xml", "*.zip", "*.npz")  # [tool.setuptools.package-data]
# What a reader of the docs runs first: the wheel must have these, whatever else changes.
MUST_HAVE = ("ioda/conf/config.yaml", "ioda/tasks/nav2d/policies/leave_penalty_seed0.zip",
             "ioda/tasks/nav2d/histories/leave_penalty_seed0.npz")


def package_files(root: Path = ROOT) -> list[str]:
    """The files under ``ioda/`` that belong in the wheel, as wheel paths.

    Tracked files and untracked files git does not ignore (a new module not yet
    committed counts), that are modules or match the declared package data.
    """
    listed = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard",
                             "ioda"], cwd=root, capture_output=True, text=True, check=True)
    names = sorted(set(listed.stdout.split()))
    return [n for n in names if (root / n).is_file()
            and (n.endswith(".py") or any(fnmatch.fnmatch(Path(n).name, p) for p in PACKAGE_DATA))]


def missing_from(wheel_names: list[str], expected: list[str]) -> list[str]:
    """The expected files (and the must-haves) that the wheel's names lack."""
    have = set(wheel_names)
    return sorted({n for n in (*expected, *MUST_HAVE) if n not in have})


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point: exit 1, listing them, when the wheel lacks files."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("wheel", type=Path)
    args = parser.parse_args(argv)
    with zipfile.ZipFile(args.wheel) as wheel:
        names = wheel.namelist()
    expected = package_files()
    missing = missing_from(names, expected)
    if missing:
        print(f"{args.wheel.name} lacks {len(missing)} of the package's files:", file=sys.stderr)
        for name in missing:
            print(f"  {name}", file=sys.stderr)
        return 1
    data = [n for n in expected if not n.endswith(".py")]
    print(f"{args.wheel.name}: all {len(expected)} package files, {len(data)} of them data "
          "(configs, models, policies, histories)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
