"""The wheel holds what a run needs (tools/wheel_contents.py; `make check-wheel` installs it)."""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import wheel_contents  # noqa: E402


def test_the_package_files_include_the_configs_policies_and_histories():
    files = wheel_contents.package_files()
    assert set(wheel_contents.MUST_HAVE) <= set(files)
    assert any(f.startswith("ioda/tasks/pour/policies/") and f.endswith(".zip") for f in files)
    assert any(f.startswith("ioda/tasks/pour/histories/") and f.endswith(".npz") for f in files)
    assert any(f.startswith("ioda/tasks/nav2d/conf/") and f.endswith(".yaml") for f in files)
    assert not any("__pycache__" in f or f.endswith(".pyc") for f in files)


def test_a_wheel_without_a_shipped_history_is_caught():
    files = wheel_contents.package_files()
    dropped = "ioda/tasks/nav2d/histories/return_seed3.npz"
    assert dropped in files
    assert wheel_contents.missing_from([f for f in files if f != dropped], files) == [dropped]
    assert wheel_contents.missing_from(files, files) == []


@pytest.mark.slow
def test_the_built_wheel_holds_every_package_file(tmp_path):
    pytest.importorskip("build")
    src = tmp_path / "src"  # a copy: the build leaves no build/ or egg-info in the checkout
    for name in [*wheel_contents.package_files(), "pyproject.toml", "README.md", "LICENSE"]:
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, src / name)
    done = subprocess.run([sys.executable, "-m", "build", "--wheel", "--outdir", str(tmp_path / "dist"),
                           str(src)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-3000:]
    (wheel,) = (tmp_path / "dist").glob("ioda_control-*.whl")
    assert wheel_contents.main([str(wheel)]) == 0
    with zipfile.ZipFile(wheel) as zf:
        metadata = next(n for n in zf.namelist() if n.endswith(".dist-info/METADATA"))
        text = zf.read(metadata).decode()
    assert "License-Expression: MIT" in text
