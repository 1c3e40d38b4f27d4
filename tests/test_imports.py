"""First contact: importing ioda is cheap, and the built-in envs are known to gymnasium."""

import json
import subprocess
import sys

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
