"""First contact: importing ioda is cheap, the built-in envs are known to gymnasium, and the
package's floors hold (import-linter's contracts in pyproject.toml)."""

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

HEAVY = ("torch", "mujoco", "stable_baselines3")


def run_python(code: str) -> str:
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout


def test_import_and_the_registry_do_not_load_physics_policies_or_torch():
    out = run_python(
        "import json, sys, ioda\n"
        "for kind in ('detector', 'metric', 'search', 'task'):\n"
        "    ioda.registry(kind)\n"
        f"print(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))\n")
    assert json.loads(out) == []


def test_gymnasium_makes_the_builtin_envs_after_import_ioda():
    out = run_python(
        "import gymnasium, ioda\n"
        "for env_id in ('ioda/Nav2D-v0', 'ioda/Pour-v0'):\n"
        "    env = gymnasium.make(env_id)\n"
        "    obs, _ = env.reset(seed=0)\n"
        "    print(env_id, obs.shape)\n")
    assert "ioda/Nav2D-v0 (4,)" in out and "ioda/Pour-v0 (8,)" in out


def test_the_import_rules_hold():
    """Core imports nothing above it; stats only core; plugins and tasks only core and stats;
    bench, report, play and testing never name a task ([tool.importlinter] in pyproject.toml)."""
    code = ("import sys\nfrom importlinter.cli import lint_imports\n"
            "sys.exit(lint_imports(config_filename='pyproject.toml', no_cache=True, no_logo=True))\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                          cwd=REPO)
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-2000:]
    assert "BROKEN" not in done.stdout and "KEPT" in done.stdout
