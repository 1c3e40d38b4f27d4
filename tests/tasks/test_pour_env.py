"""Tests of the flower-watering environment ``ioda/Pour-v0`` and its shipped carry policy."""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import ioda
import ioda.tasks.pour as pour
from ioda.tasks.pour.env import PourEnv, pour_error
from ioda.tasks.pour.model import BED_GOAL, BED_START, BIN_TARGET_G, PourLayout, build_xml


def run(env: PourEnv, action, n: int) -> dict:
    """Step ``env`` ``n`` times with a constant action; return the last info."""
    info = {}
    for _ in range(n):
        _, _, terminated, truncated, info = env.step(np.asarray(action, dtype=np.float32))
        assert not terminated and not truncated
    return info


def pour_over_middle_bin(direction: float, n_beads: int = 60,
                         freeze: bool = True) -> tuple[PourEnv, dict]:
    """Hold the cup over bin 2 (x = 0), roll it fully over, and let the beads settle."""
    env = PourEnv(n_beads=n_beads, task="bed", max_steps=1000, freeze_settled=freeze)
    env.reset(seed=0, options={"start": (0.0, 0.0, 0.3), "goal": (0.5, 0.0, 0.3)})
    run(env, (0, 0, 0, direction), 40)  # 2 s at 1.5 rad/s: past 150 deg
    return env, run(env, (0, 0, 0, 0), 30)  # 1.5 s to settle


@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize("n_beads", [0, 8])
def test_check_env(n_beads):
    check_env(PourEnv(n_beads=n_beads).unwrapped)


def test_registered_and_reimport_safe():
    importlib.reload(pour)
    env = gym.make("ioda/Pour-v0", n_beads=0)
    obs, info = env.reset(seed=1)
    assert obs.shape == (8,) and obs.dtype == np.float32
    for key in (
        "cup_pos",
        "roll_deg",
        "peak_speed",
        "beads_in_cup",
        "bin_mass_g",
        "scale_g",
        "beads_lost",
        "spilling",
        "spill_rule",
        "is_success",
    ):
        assert key in info
    env.close()


def test_seed_reproduces_episode():
    def rollout():
        env = PourEnv(n_beads=12)
        obs, _ = env.reset(seed=7)
        out = [obs]
        for a in np.random.default_rng(0).uniform(-1, 1, size=(5, 4)):
            out.append(env.step(a)[0])
        return np.array(out), env.bead_positions()

    (obs_a, beads_a), (obs_b, beads_b) = rollout(), rollout()
    np.testing.assert_array_equal(obs_a, obs_b)
    np.testing.assert_array_equal(beads_a, beads_b)
    env = PourEnv()
    first = env.reset(seed=1)[0]
    assert not np.array_equal(first, env.reset(seed=2)[0])


def test_options_and_curriculum():
    env = PourEnv()
    obs, info = env.reset(seed=0, options={"start": BED_START, "goal": BED_GOAL})
    np.testing.assert_allclose(obs[:3], np.subtract(BED_GOAL, BED_START), atol=1e-6)
    env.set_curriculum(0.0)
    for seed in range(5):
        _, info = env.reset(seed=seed)
        assert info["distance"] < 1e-6
    with pytest.raises(ValueError, match="curriculum"):
        env.set_curriculum(1.5)


def test_targets_ramp_without_overshoot():
    env = PourEnv()
    env.reset(seed=0, options={"start": BED_START, "goal": BED_GOAL})
    speeds = [run(env, (0.6, 0, 0, 0), 1)["peak_speed"] for _ in range(10)]
    assert max(speeds) <= 0.06 + 1e-4  # 0.6 * 0.1 m/s, approached from below
    assert speeds[-1] > 0.058
    assert np.all(np.diff(speeds) >= -1e-5)  # a monotone ramp, no saw-tooth


def test_spill_rule_on_roll_and_speed():
    env = PourEnv(task="bed")
    env.reset(seed=0, options={"start": (*BED_START, np.radians(35))})
    _, reward, _, _, info = env.step(np.zeros(4, dtype=np.float32))
    assert info["spill_rule"] and reward < -1.09
    env.reset(seed=0)
    info = run(env, (1, 0, 0, 0), 6)
    assert info["spill_rule"] and info["peak_speed"] > 0.075
    env.reset(seed=0)
    assert not run(env, (0.7, 0, 0, 0), 6)["spill_rule"]


def test_reward_is_progress_minus_step_cost():
    env = PourEnv(task="bed")
    env.reset(seed=0)
    run(env, (0.7, 0, 0, 0), 10)  # up to speed: 0.07 m/s toward the goal
    _, toward, _, _, _ = env.step(np.array([0.7, 0, 0, 0], dtype=np.float32))
    assert toward == pytest.approx(0.7 - 0.1, abs=0.02)
    for _ in range(10):
        _, away, _, _, _ = env.step(np.array([-0.7, 0, 0, 0], dtype=np.float32))
    assert away == pytest.approx(-0.7 - 0.1, abs=0.02)


def test_start_roll_is_bounded_and_level_when_asked():
    level = PourEnv(start_roll_deg=0.0)
    assert all(level.reset(seed=s)[0][3] == 0.0 for s in range(3))
    rolls = [PourEnv().reset(seed=s)[0][3] for s in range(20)]
    assert 0 < np.abs(rolls).max() <= np.radians(10) + 1e-6
    with pytest.raises(ValueError, match="start_roll_deg=40"):
        PourEnv(start_roll_deg=40)


def test_reaching_goal_terminates_with_bonus():
    env = PourEnv(task="bed")
    env.reset(seed=0, options={"start": (0.0, 0.0, 0.3), "goal": (0.03, 0.0, 0.3)})
    _, reward, terminated, _, info = env.step(np.zeros(4, dtype=np.float32))
    assert terminated and info["is_success"] and reward > 9


def test_level_carry_keeps_beads_in_cup():
    env = PourEnv(n_beads=200, task="bed")
    _, info = env.reset(seed=0)
    assert info["beads_in_cup"] == 200
    info = run(env, (0.7, 0, 0, 0), 40)  # 0.07 m/s along x for 2 s
    assert info["cup_pos"][0] > -0.38
    info = run(env, (0, 0, 0, 0), 10)  # and stop
    assert info["beads_in_cup"] == 200
    assert info["beads_lost"] == 0 and not info["spilling"]


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_roll_pours_into_bin_below(direction):
    env, info = pour_over_middle_bin(direction)
    assert info["beads_in_cup"] == 0
    masses = info["bin_mass_g"]
    assert masses[2] >= 0.8 * env.n_beads * env.layout.bead_mass * 1000


def test_scales_agree_with_counted_mass():
    _, info = pour_over_middle_bin(1.0)
    assert info["bin_mass_g"][2] > 50
    np.testing.assert_allclose(info["scale_g"], info["bin_mass_g"], atol=6.0, rtol=0.05)


def test_beads_at_rest_are_frozen_and_still_weighed():
    (live, _), (fast, _) = (pour_over_middle_bin(1.0, 40, freeze) for freeze in (False, True))
    infos = [run(env, (0, 0, 0, 0), 20) for env in (live, fast)]
    assert live.n_frozen == 0 and fast.n_frozen >= 30
    np.testing.assert_array_equal(infos[0]["bin_mass_g"], infos[1]["bin_mass_g"])
    np.testing.assert_allclose(infos[1]["scale_g"], infos[1]["bin_mass_g"], atol=6.0, rtol=0.05)
    fast.reset(seed=0)
    assert fast.n_frozen == 0 and (fast.model.geom_contype[fast.beads.geoms] == 1).all()


def test_spilling_flag_during_pour():
    env = PourEnv(n_beads=30, task="bed", max_steps=1000)
    env.reset(seed=0, options={"start": (0.0, 0.0, 0.3)})
    flags = [run(env, (0, 0, 0, 1), 1)["spilling"] for _ in range(40)]
    assert not any(flags[:5]) and any(flags)


def test_pour_error():
    assert pour_error([BIN_TARGET_G] * 5) == 0
    assert pour_error([0] * 5) == 5 * BIN_TARGET_G
    assert pour_error([100, 68, 60, 0, 68]) == pytest.approx(8 + 68)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"bead_spacing": 0.009}, "overlap at the start"),
        ({"n_beads": 5000}, "does not fit in the cup"),
        ({"bin_x": (0.0, 0.1)}, "overlap"),
        ({"n_beads": -1}, "n_beads"),
        ({"bead_radius": 0.0}, "bead_radius"),
    ],
)
def test_invalid_layout_raises(kwargs, match):
    with pytest.raises(ValueError, match=match):
        build_xml(PourLayout(**kwargs))


def test_invalid_env_arguments_raise():
    with pytest.raises(ValueError, match="n_beads=5000"):
        PourEnv(n_beads=5000)
    with pytest.raises(ValueError, match="task"):
        PourEnv(task="juggle")
    with pytest.raises(ValueError, match="render_mode"):
        PourEnv(render_mode="human")


def test_nan_state_ends_episode_without_crashing():
    env = PourEnv(n_beads=5)
    env.reset(seed=0)
    env.data.qvel[0] = np.nan
    obs, _, terminated, truncated, info = env.step(np.zeros(4, dtype=np.float32))
    assert terminated and not truncated
    assert "diverged" in info["error"]
    assert env.observation_space.contains(obs)
    assert env.step(np.zeros(4, dtype=np.float32))[2]  # stays terminated until reset
    obs, info = env.reset(seed=0)
    assert np.isfinite(obs).all() and "error" not in info


@pytest.mark.parametrize("seed", pour.POLICY_SEEDS)
def test_shipped_policies_carry_the_bed_at_the_study_pace(seed):
    from ioda.core.policy_files import load_sac_actor
    from ioda.tasks.pour.train import carry

    policy = load_sac_actor(pour.policy_path(seed))
    res = carry(policy, PourEnv(n_beads=0, task="bed"), seed=0)
    assert res["success"] and res["spill_steps"] == 0
    assert 10.0 <= res["steps"] * 0.05 <= 20.0  # the pace the issue asks for
    assert np.linalg.norm(res["final_info"]["cup_pos"] - np.array(BED_GOAL)) < 0.05


def test_unknown_policy_seed_names_the_shipped_ones():
    with pytest.raises(ValueError, match="task.policy_seed=7 has no shipped policy; shipped seeds: 0, 1, 2"):
        pour.policy_path(7)


@pytest.mark.slow
def test_shipped_policy_random_goals():
    from ioda.tasks.pour.train import evaluate, load_carry_policy

    res = evaluate(ioda.sb3_policy(load_carry_policy()), n_episodes=50)
    assert res["success"] >= 0.9 and res["bed_success"]


@pytest.mark.slow
def test_shipped_policy_level_carry_keeps_full_cup():
    from ioda.tasks.pour.train import carry, load_carry_policy

    res = carry(ioda.sb3_policy(load_carry_policy()), PourEnv(n_beads=200, task="bed"), seed=0)
    assert res["success"]
    assert res["final_info"]["beads_in_cup"] == 200


REPO = Path(__file__).resolve().parents[2]
RENDER_SCRIPT = textwrap.dedent(
    """
    import sys
    from ioda.core.video import save_video
    from ioda.tasks.pour.env import PourEnv
    env = PourEnv(n_beads=4, render_mode="rgb_array", width=64, height=48)
    env.reset(seed=0)
    frames = [env.render(), env.render()]
    env.close()
    assert frames[0].shape == (48, 64, 3), frames[0].shape
    assert frames[0].std() > 1.0, "blank frame"
    save_video(frames, sys.argv[1], fps=20)
    print("OK")
    """
)


def run_offscreen(args: list[str], timeout: int) -> subprocess.CompletedProcess:
    """Run ``python *args`` under the first offscreen GL backend that works; skip if none."""
    errors = []
    for backend in ("egl", "osmesa"):
        env = {**os.environ, "MUJOCO_GL": backend, "PYOPENGL_PLATFORM": backend}
        proc = subprocess.run([sys.executable, *args], env=env, cwd=REPO, capture_output=True,
                              text=True, timeout=timeout)
        if proc.returncode == 0:
            return proc
        errors.append(f"{backend}: {proc.stderr.strip().splitlines()[-1:]}")
    pytest.skip(f"no offscreen GL backend available ({'; '.join(errors)})")


def test_render_frame_and_gif(tmp_path):
    gif = tmp_path / "pour.gif"
    proc = run_offscreen(["-c", RENDER_SCRIPT, str(gif)], timeout=120)
    assert "OK" in proc.stdout and gif.stat().st_size > 0


def test_video_command_films_a_trial(tmp_path):
    gif = tmp_path / "rl.gif"
    proc = run_offscreen([str(REPO / "benchmarks" / "pour_video.py"), "condition=rl", "task.n_beads=4",
                          "task.max_steps=6", "task.settle_s=0.1", f"cache_dir={tmp_path / 'cache'}",
                          "--out", str(gif), "--every", "2", "--width", "64", "--height", "48"],
                         timeout=300)
    # The reset, every 2nd of 6 trial steps and of the 2 settling steps: 5 frames.
    assert "5 frames" in proc.stdout and gif.stat().st_size > 0
