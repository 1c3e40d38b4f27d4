"""Train the lander's main-engine policy with SAC, in the one setup every shipped actor used.

The training distribution: gymnasium's LunarLander starts (top centre, a random push),
flat ground, and the ideal lateral pilot ([lateral_command][ioda.tasks.lander.users.lateral_command])
steering the side engines to a target drawn uniformly on the pad's middle,
``[-TRAIN_TARGET, TRAIN_TARGET]``. SAC sees the 8-d observation and drives the main
engine alone (a 1-d action), with LunarLander's own reward; episodes are cut at
``EPISODE_STEPS``. The setup (`SETUP`): 64x64 networks, one gradient step per step, the
replay buffer opened with 2,000 steps of gymnasium's heuristic main engine plus Gaussian
noise (std 0.3; without them SAC hovered above the ground through 40,000 steps on one of
two seeds tried), batches of 256, learning rate 7.3e-4, target update tau 0.01,
keeping the checkpoint that lands on the pad most often in 10 evaluation episodes (every
2,500 steps; [ioda.core.training][]'s rollout, evaluation and checkpoint). The actor and
the twin critic (for ``value_gate``) are shipped, each as an ``.npz``
([ioda.tasks.lander.policy][]); the SB3 zip is not.

Example:
    python -m ioda.tasks.lander.train --seed 0
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

from ioda.core import training
from ioda.core.files import atomic_write
from ioda.core.sac_critic import load_sac_critic
from ioda.core.validation import check_int
from ioda.tasks.lander import policy_path
from ioda.tasks.lander.env import PAD_HALF_WIDTH, LanderEnv
from ioda.tasks.lander.policy import actor_arrays_from_zip, critic_path_of, save_actor, save_critic
from ioda.tasks.lander.users import lateral_command

SETUP: dict[str, Any] = {"steps": 30_000, "net_arch": (64, 64), "demonstrations": 2000,
                         "demonstration_noise": 0.3, "learning_rate": 7.3e-4, "tau": 0.01,
                         "eval_freq": 2500, "eval_episodes": 10}
"""The training setup of every shipped actor."""
TRAIN_TARGET = 0.1
"""The training pilot's targets are uniform in ``[-TRAIN_TARGET, TRAIN_TARGET]``."""
EPISODE_STEPS = 500
"""Training and evaluation episodes are cut after this many steps."""


class PilotedLander(gymnasium.Env):
    """The training env: the ideal pilot on the side engines, the learner on the main engine.

    Args:
        target_range: the pilot's target is uniform in ``[-target_range, target_range]``.
        max_steps: steps before truncation.
    """

    metadata = {"render_modes": []}

    def __init__(self, target_range: float = TRAIN_TARGET, max_steps: int = EPISODE_STEPS):
        self.lander = LanderEnv()
        self.target_range, self.max_steps = float(target_range), int(max_steps)
        self.observation_space = self.lander.observation_space
        self.action_space = gymnasium.spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
        self._obs, self._steps = None, 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        target = float(self.np_random.uniform(-self.target_range, self.target_range))
        self._obs, info = self.lander.reset(seed=int(self.np_random.integers(2**31)),
                                            options={"target": target})
        self._steps = 0
        return self._obs, info

    def step(self, action):
        main = float(np.clip(np.asarray(action, dtype=np.float64).reshape(-1)[0], -1.0, 1.0))
        side = lateral_command(self._obs, self.lander.target)
        self._obs, reward, terminated, _, info = self.lander.step(np.array([main, side]))
        self._steps += 1
        info["side"] = side  # the pilot's command, for the history's actions
        return self._obs, reward, terminated, self._steps >= self.max_steps, info


def heuristic_main(obs) -> float:
    """Gymnasium's heuristic main engine (its ``hover_todo``), aimed at the ground.

    The demonstrator whose noisy steps open the replay buffer. Example:
        >>> heuristic_main([0.0, 1.0, 0.0, -0.5, 0.0, 0.0, 0.0, 0.0])
        -1.0
    """
    s = np.asarray(obs, dtype=np.float64).reshape(-1)
    hover = -s[3] * 0.5 if (s[6] or s[7]) else -s[1] * 0.5 - s[3] * 0.5
    return float(np.clip(hover * 20.0 - 1.0, -1.0, 1.0))


def add_demonstrations(buffer, env: PilotedLander, steps: int, noise: float, seed: int) -> int:
    """Put ``steps`` transitions of the noisy heuristic main engine into SB3's replay ``buffer``.

    Each action is `heuristic_main` plus Gaussian noise of std ``noise``, clipped to
    [-1, 1]; episodes restart from consecutive seeds. Returns the episodes begun.
    """
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    episodes = 1
    for _ in range(steps):
        action = np.clip([heuristic_main(obs) + noise * rng.normal()], -1.0, 1.0).astype(np.float32)
        nxt, reward, terminated, truncated, _ = env.step(action)
        buffer.add(obs[None], nxt[None], action[None], np.array([reward]),
                   np.array([terminated or truncated]),
                   [{"TimeLimit.truncated": bool(truncated and not terminated)}])
        obs = nxt
        if terminated or truncated:
            obs, _ = env.reset(seed=seed + episodes)
            episodes += 1
    return episodes


def on_pad(rollout: training.Rollout) -> bool:
    """The rollout ended at rest on both legs, on the pad, not crashed."""
    return bool(rollout.final_info["landed"]
                and abs(rollout.observations[-1][0]) <= PAD_HALF_WIDTH)


def evaluate(policy: training.Policy, env: PilotedLander, episodes: int, seed: int) -> dict[str, float]:
    """``success`` (landed on the pad) and ``mean_return`` of the 1-d ``policy`` on ``env``."""
    runs = training.evaluate(policy, env, episodes, seed, succeeded=on_pad)
    crashed = float(np.mean([r.final_info["crashed"] for r in runs.rollouts]))
    return {"success": runs.success, "mean_return": runs.mean_return, "crashed": crashed}


def train(seed: int, out: str | os.PathLike, *, steps: int = SETUP["steps"],
          net_arch: tuple[int, ...] = SETUP["net_arch"],
          demonstrations: int = SETUP["demonstrations"], eval_freq: int = SETUP["eval_freq"],
          eval_episodes: int = SETUP["eval_episodes"], progress: bool = True) -> dict[str, Any]:
    """Train SAC on [PilotedLander][ioda.tasks.lander.train.PilotedLander]; write the best actor.

    Args:
        seed: seeds the model, the training env and (offset) the evaluation episodes.
        out: the actor ``.npz`` to write; a ``.json`` with the run's summary beside it.
        steps: environment steps of training.
        net_arch: hidden widths of the actor and critics.
        demonstrations: noisy heuristic steps put into the replay buffer before learning
            ([add_demonstrations][ioda.tasks.lander.train.add_demonstrations]); learning
            starts on them at once.
        eval_freq: evaluate every this many steps (and at the end).
        eval_episodes: episodes per evaluation.
        progress: show a progress bar and each evaluation.

    Returns:
        The run's summary (also written to the ``.json``).
    """
    check_int("steps", steps, low=1)
    import torch
    from stable_baselines3 import SAC

    torch.set_num_threads(1)
    out = Path(out)
    env, eval_env = PilotedLander(), PilotedLander()
    env.reset(seed=seed)
    check_int("demonstrations", demonstrations, low=1)
    model = SAC("MlpPolicy", env, seed=seed, verbose=0,
                buffer_size=min(steps + demonstrations, 200_000), learning_starts=0, batch_size=256,
                learning_rate=SETUP["learning_rate"], tau=SETUP["tau"],
                policy_kwargs={"net_arch": list(net_arch)}, device="cpu")
    t0 = time.perf_counter()
    add_demonstrations(model.replay_buffer, PilotedLander(), demonstrations,
                       SETUP["demonstration_noise"], 50_000 + 1000 * seed)
    with tempfile.TemporaryDirectory() as tmp:
        best = Path(tmp) / "best.zip"
        checkpoint = training.BestCheckpoint(
            best, steps, max(1, min(eval_freq, steps)),
            lambda policy: evaluate(policy, eval_env, eval_episodes, 10_000 + 1000 * seed), _rank,
            progress=progress, desc=f"SAC seed {seed}")
        model.learn(total_timesteps=steps, callback=checkpoint.callback())
        save_actor(actor_arrays_from_zip(best), out, env.action_space.low, env.action_space.high)
        save_critic(load_sac_critic(best), critic_path_of(out))
    result = checkpoint.best_result or {}
    summary = {"file": out.name, "seed": seed, "steps": steps,
               "best_success": result.get("success"), "best_crashed": result.get("crashed"),
               "best_return": result.get("mean_return"), "best_step": checkpoint.best_step,
               "eval_episodes": eval_episodes, "eval_freq": eval_freq,
               "demonstrations": demonstrations,
               "demonstration_noise": SETUP["demonstration_noise"], "net_arch": list(net_arch),
               "learning_rate": SETUP["learning_rate"], "tau": SETUP["tau"],
               "train_target": TRAIN_TARGET, "episode_steps": EPISODE_STEPS,
               "evaluations": [{k: v for k, v in h.items() if k != "saved"} for h in checkpoint.history],
               "wall_seconds": round(time.perf_counter() - t0, 1)}
    text = json.dumps(summary, indent=2) + "\n"
    atomic_write(out.with_suffix(".json"), lambda f: f.write(text.encode()))
    return summary


def _rank(result: dict[str, float]) -> tuple[float, float]:
    return result["success"], result["mean_return"]


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=None, help="the actor .npz (default: the shipped one)")
    parser.add_argument("--steps", type=int, default=SETUP["steps"],
                        help=f"training steps (default, as shipped: {SETUP['steps']})")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    out = args.out or policy_path(args.seed)
    summary = train(args.seed, out, steps=args.steps, progress=not args.no_progress)
    summary.pop("evaluations")
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
