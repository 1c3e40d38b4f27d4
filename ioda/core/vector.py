"""Partitioned control over a gymnasium vector env: one batched IODA step for all sub-envs.

```
envs = vector_env([env_0, env_1, env_2, env_3])     # SyncVectorEnv, autoreset DISABLED
venv = VectorPartitionedControl(envs, controller)   # the user's axes of every sub-env
episodes = run_episodes(venv, trial_of, n, max_steps)   # run_episode, n episodes at a time
```

Each [step][ioda.core.vector.VectorPartitionedControl.step] calls the IODA step's
``imagine`` once on the states of every running sub-env, and the policy once on the
states it should see; then it steps the vector env. The answers are those of
[ioda.PartitionedControl][] row by row: a step of ``n`` sub-envs records what ``n``
serial steps would, bit for bit, when the policy and the step's parts give the same row
whether asked alone or in a batch (the SAC actor here does, see
[policy_rows][ioda.core.vector.policy_rows]; the built-in searches and detectors do for
the small batches of a vector env: Deep SVDD up to 16 rows).

Sub-envs end at different times, and an episode also ends where the env does not know it
(the task's success, the step budget, an error), so the vector env runs with
``AutoresetMode.DISABLED`` and [run_episodes][ioda.core.vector.run_episodes] resets each
sub-env itself, with its next trial's own seed and options; a sub-env with no episode left
is parked (its steps touch nothing) until every episode has ended.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, SyncVectorEnv, VectorEnv, VectorWrapper
from gymnasium.vector.utils import batch_space, create_empty_array

from ioda.core.controller import Controller, EpisodePredicate
from ioda.core.episode import Episode, User, check_observation
from ioda.core.errors import IODAError
from ioda.core.expectation import UserExpectation
from ioda.core.task import Trial
from ioda.core.validation import check_int

RAW = "ioda_raw"
"""The info key under which a sub-env passes its own observation and info dict, untouched."""
PARK = "park"
"""A sub-env's reset options that park it: it keeps its last observation and is not stepped."""


class RawStep:
    """A sub-env's own observation and info, kept whole through the vector env's info merging."""

    __slots__ = ("obs", "info")

    def __init__(self, obs, info: dict[str, Any]):
        self.obs, self.info = obs, info

    def __eq__(self, other) -> bool:  # gymnasium's env checker compares infos
        from gymnasium.utils.env_checker import data_equivalence

        return isinstance(other, RawStep) and data_equivalence(
            (self.obs, self.info), (other.obs, other.info), exact=True)

    __hash__ = None


class SubEnv(gym.Wrapper):
    """One sub-env of a partitioned vector env (what [vector_env][ioda.core.vector.vector_env] wraps).

    Its reset takes its own options from ``options["per_env"][index]`` (gymnasium's vector
    reset passes one options dict to every sub-env), and the entry [PARK][ioda.core.vector.PARK]
    parks it: until the next reset it returns its last observation and steps nothing. Its
    observation and info dict travel under the info key [RAW][ioda.core.vector.RAW] as they
    came from the env (the vector env casts observations to its space's dtype and splits
    info dicts into arrays).

    Args:
        env: the env.
        index: its position in the vector env.
    """

    def __init__(self, env: gym.Env, index: int):
        super().__init__(env)
        self.sub_env_index = int(index)
        self.parked = False
        self._last_obs = None

    def reset(self, *, seed=None, options=None):
        if options is not None and "per_env" in options:
            options = options["per_env"][self.sub_env_index]
            if isinstance(options, str) and options == PARK:
                if self._last_obs is None:  # never reset: zeros stand for its observation
                    self._last_obs = create_empty_array(self.observation_space, n=1, fn=np.zeros)[0]
                self.parked = True
                return self._last_obs, {}
        self.parked = False
        obs, info = self.env.reset(seed=seed, options=options)
        self._last_obs = obs
        return obs, {RAW: RawStep(obs, info)}

    def step(self, action):
        if self.parked:
            return self._last_obs, 0.0, False, False, {}
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._last_obs = obs
        return obs, reward, terminated, truncated, {RAW: RawStep(obs, info)}


def vector_env(envs: Sequence[gym.Env]) -> SyncVectorEnv:
    """A ``SyncVectorEnv`` of ``envs`` (distinct objects), each a [SubEnv][ioda.core.vector.SubEnv],
    with ``AutoresetMode.DISABLED``: what
    [VectorPartitionedControl][ioda.core.vector.VectorPartitionedControl] runs on."""
    envs = list(envs)
    if not envs:
        raise IODAError("a vector env needs at least one env, got none")
    if len({id(env) for env in envs}) != len(envs):
        raise IODAError("the envs of a vector env must be distinct objects (each sub-env keeps its "
                        "own state); copy the env, e.g. copy.deepcopy(env)")
    return SyncVectorEnv([_SubEnvFactory(env, i) for i, env in enumerate(envs)], copy=False,
                         autoreset_mode=AutoresetMode.DISABLED)


class _SubEnvFactory:
    """``() -> SubEnv(env, index)``: an env function of the vector env."""

    def __init__(self, env: gym.Env, index: int):
        self.env, self.index = env, index

    def __call__(self) -> SubEnv:
        return SubEnv(self.env, self.index)


def policy_rows(policy: Callable[[np.ndarray], np.ndarray], states: np.ndarray, *,
                batch: bool | None = None) -> np.ndarray:
    """The policy's actions ``(n, a)`` at ``states`` ``(n, d)``, in one call where it can.

    A policy with a ``rows`` method (``(n, d) -> (n, a)``, each row what a one-state call
    gives, as [SACActor.rows][ioda.core.sac_actor.SACActor.rows]) is asked once (a batched
    matrix product rounds differently from a one-row one, and a last-bit difference grows
    into another trajectory). Any other policy is asked
    once with the batch when ``batch=True`` (it takes ``(n, d)``; its rows may then differ
    from one-state calls in the last bits), else row by row (the default).
    """
    rows = getattr(policy, "rows", None)
    if callable(rows):
        return np.asarray(rows(states))
    if batch:
        return np.asarray(policy(states))
    return np.stack([np.asarray(policy(row)) for row in states])


def act_batch(controller: Controller, obs: np.ndarray, user_actions: Sequence,
              failures: Sequence[Callable[[np.ndarray], bool] | None], *,
              batch_policy: bool | None = None) -> tuple[np.ndarray, list[dict], float]:
    """[Controller.act][ioda.Controller.act] for ``n`` states at once: one ``imagine``, one policy call.

    Args:
        controller: the controller of one condition.
        obs: ``(n, d)`` real observations, one per sub-env.
        user_actions: the users' commands, one per row.
        failures: each row's failure predicate (its sub-env's), for ``stop``.
        batch_policy: see [policy_rows][ioda.core.vector.policy_rows].

    Returns:
        The full actions ``(n, a)``, the info dict of each row (``Controller.act``'s,
        without ``ioda_seconds``) and the seconds the batched IODA step took.
    """
    n = len(obs)
    infos = [{"ood": False, "score": None, "policy_obs": obs[i], "distance": 0.0, "index": -1,
              "stopped": False} for i in range(n)]
    seconds = 0.0
    policy_obs = obs
    if controller.condition == "ioda":
        t0 = time.perf_counter()
        imagined, ood, extra = controller.ioda.imagine(obs)
        seconds = time.perf_counter() - t0
        for i, info in enumerate(infos):
            info["score"] = float(extra["score"][i])
        if ood.any():
            # As Controller.act: a float observation keeps its dtype, an integer one is
            # given as float64 (here the whole batch, so that it stays one array).
            dtype = obs.dtype if obs.dtype.kind == "f" else np.float64
            policy_obs = obs.astype(dtype, copy=True)
            policy_obs[ood] = imagined[ood]
            for i in np.flatnonzero(ood):
                infos[i].update(ood=True, distance=float(extra["distance"][i]),
                                index=int(extra["index"][i]), policy_obs=policy_obs[i])
    elif controller.monitor is not None:
        t0 = time.perf_counter()
        _, ood, extra = controller.monitor.imagine(obs)
        seconds = time.perf_counter() - t0
        for i, info in enumerate(infos):
            info.update(score=float(extra["score"][i]), ood=bool(ood[i]))
    try:
        robot = policy_rows(controller.policy, policy_obs, batch=batch_policy)
    except (ValueError, TypeError, RuntimeError) as exc:
        raise IODAError(f"the policy's output for a batch of {n} states is not an action array "
                        f"({exc}); return {controller.partition.action_dim} numbers per state") from exc
    if robot.ndim != 2 or len(robot) != n:
        raise IODAError(f"the policy gave shape {robot.shape} for a batch of {n} states; expected "
                        f"({n}, {controller.partition.action_dim})")
    stopped = np.zeros(n, dtype=bool)
    if controller.condition == "stop":
        for i in range(n):
            if failures[i](obs[i]):
                stopped[i] = infos[i]["stopped"] = True
    actions = compose_rows(controller.partition, user_actions, robot, stopped)
    return actions, infos, seconds


def compose_rows(partition, user_actions: Sequence, robot: np.ndarray,
                 stopped: np.ndarray) -> np.ndarray:
    """``partition.compose`` of each row, in one go: ``(n, a)`` float64; ``stopped`` rows' robot
    axes are zero (STOP). A row that ``compose`` would refuse is refused by it, with its message."""
    n = len(robot)
    users = np.asarray(user_actions) if n else np.zeros((0, len(partition.user_axes)))
    shape_ok = users.shape == (n, len(partition.user_axes)) and robot.shape == (n, partition.action_dim)
    if shape_ok and users.dtype.kind in "fiu" and robot.dtype.kind in "fiu":
        full = np.zeros((n, partition.action_dim))
        full[:, list(partition.user_axes)] = users
        robot_axes = list(partition.robot_axes)
        full[:, robot_axes] = robot[:, robot_axes]
        if stopped.any():
            full[np.ix_(np.flatnonzero(stopped), robot_axes)] = 0.0
        if np.isfinite(full).all():
            return full
    # Something compose refuses: let it say what, for the first row it refuses.
    return np.stack([partition.compose(user_actions[i],
                                       np.zeros(robot[i].shape) if stopped[i] else robot[i])
                     for i in range(n)])


def check_batchable(controller: Controller, num_envs: int) -> None:
    """Refuse a step that cannot serve ``num_envs`` episodes with one batched call.

    A ``stateful`` detector (a window over an episode's scores) reads the rows of one
    call as one episode's next states, and time-varying thresholds count the rows as
    steps of one episode; with several sub-envs the rows are several episodes.
    """
    if num_envs == 1:
        return
    for role, step in (("IODA step", controller.ioda), ("monitor", controller.monitor)):
        if step is None:
            continue
        detector = step.detector
        name = getattr(type(detector), "name", type(detector).__name__)
        if type(detector).stateful:
            raise IODAError(f"the {role}'s detector {name!r} is stateful (its score depends on its "
                            f"episode's earlier states), so one batched call cannot score the "
                            f"states of {num_envs} episodes; run it one episode at a time "
                            "(vector_envs=1)")
        if detector.time_thresholds_ is not None:
            raise IODAError(f"the {role}'s detector {name!r} has time-varying thresholds (one per "
                            f"bin of steps since its episode's start), so one batched call cannot "
                            f"judge the states of {num_envs} episodes; run it one episode at a "
                            "time (vector_envs=1)")


class VectorPartitionedControl(VectorWrapper):
    """[ioda.PartitionedControl][] over a vector env: the users' axes of every sub-env.

    Each [step][ioda.core.vector.VectorPartitionedControl.step] takes one command per
    sub-env, asks the controller for the full actions of every running sub-env with one
    batched ``imagine`` and one policy call ([act_batch][ioda.core.vector.act_batch]),
    clips them as ``PartitionedControl`` does and steps the vector env. ``infos["ioda"]``
    holds each sub-env's controller info (None for a parked one); ``last_actions`` the
    actions sent, ``last_ioda_seconds`` the batched IODA step's time.

    Args:
        env: a vector env from [vector_env][ioda.core.vector.vector_env] (sub-envs that
            are [SubEnv][ioda.core.vector.SubEnv], autoreset disabled).
        controller: the controller of one condition; its IODA step is shared.
        clip: clip each action to the env's bounds (else an out-of-bounds one is an error).
        failures: one failure predicate per sub-env, for ``stop``: a predicate that reads
            its env or keeps per-episode state ([EpisodePredicate][ioda.core.controller.EpisodePredicate])
            must be each sub-env's own. Default: the controller's, for every sub-env
            (refused for an ``EpisodePredicate`` when there are several).
        batch_policy: see [policy_rows][ioda.core.vector.policy_rows].

    Raises:
        IODAError: for a vector env with autoreset, sub-envs that are not ``SubEnv``, an
            action space that does not fit the partition, a stateful detector with several
            sub-envs ([check_batchable][ioda.core.vector.check_batchable]), or shared
            per-episode failure predicates.
    """

    def __init__(self, env: VectorEnv, controller: Controller, clip: bool = True,
                 failures: Sequence[Callable[[np.ndarray], bool]] | None = None,
                 batch_policy: bool | None = None):
        super().__init__(env)
        mode = env.metadata.get("autoreset_mode")
        if mode != AutoresetMode.DISABLED:
            raise IODAError(f"the vector env's autoreset mode is {mode}; partitioned control "
                            "resets each sub-env itself (an episode also ends on the task's success "
                            "or the step budget), so it needs AutoresetMode.DISABLED: build it "
                            "with ioda.core.vector.vector_env")
        n = env.num_envs
        try:
            indices = list(env.get_attr("sub_env_index"))
        except AttributeError:
            indices = None
        if indices != list(range(n)):
            raise IODAError("the vector env's sub-envs must be ioda.core.vector.SubEnv wrappers "
                            "(they carry each env's own observation and per-env reset options); "
                            "build it with ioda.core.vector.vector_env")
        space = env.single_action_space
        dim = controller.partition.action_dim
        if not isinstance(space, gym.spaces.Box) or space.shape != (dim,):
            raise IODAError(f"the env's action space must be a Box of shape ({dim},) to match "
                            f"the partition, got {space}")
        check_batchable(controller, n)
        if failures is None:
            if controller.condition == "stop" and isinstance(controller.failure, EpisodePredicate) \
                    and n > 1:
                raise IODAError(f"the failure predicate {type(controller.failure).__name__} keeps "
                                f"per-episode state; give each of the {n} sub-envs its own "
                                "(failures=[...])")
            failures = [controller.failure] * n
        failures = list(failures)
        if len(failures) != n:
            raise IODAError(f"failures holds {len(failures)} predicates for {n} sub-envs")
        axes = list(controller.partition.user_axes)
        self.single_action_space = gym.spaces.Box(space.low[axes], space.high[axes],
                                                  dtype=space.dtype)
        self.action_space = batch_space(self.single_action_space, n)
        self.controller, self.clip, self.failures = controller, bool(clip), failures
        self.batch_policy = batch_policy
        self._obs: list[Any] = [None] * n
        self._running = np.zeros(n, dtype=bool)
        self.last_actions = np.zeros((n, dim), dtype=space.dtype)
        self.last_ioda_seconds = 0.0
        self.clipped_steps = 0

    @property
    def running(self) -> np.ndarray:
        """``(n,)`` bool: which sub-envs were reset and are not parked."""
        return self._running.copy()

    def reset(self, *, seed=None, options=None):
        """Reset sub-envs as gymnasium's vector reset does (``options["reset_mask"]`` picks them).

        ``options["per_env"]`` gives each sub-env its own options
        ([SubEnv][ioda.core.vector.SubEnv]; the entry ``PARK`` parks it). Each reset
        sub-env's failure predicate and the IODA step's per-episode state are reset.
        """
        options = dict(options) if options is not None else None
        mask = np.ones(self.num_envs, dtype=bool)
        if options is not None and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"], dtype=bool).copy()
        per_env = options.get("per_env") if options is not None else None
        obs, infos = self.env.reset(seed=seed, options=options)
        raw = infos.get(RAW)
        for i in np.flatnonzero(mask):
            parked = per_env is not None and isinstance(per_env[i], str) and per_env[i] == PARK
            self._running[i] = not parked
            if not parked:
                self._obs[i] = raw[i].obs
                if isinstance(self.failures[i], EpisodePredicate):
                    self.failures[i].reset()
        # The steps only (their trackers; a stateful detector's window, with one sub-env):
        # Controller.reset would also reset one sub-env's failure predicate mid-episode.
        for step in (self.controller.ioda, self.controller.monitor):
            if step is not None:
                step.reset()
        return obs, infos

    def reset_sub_envs(self, mask, seeds: Sequence[int | None], options: Sequence[Any]):
        """Reset the sub-envs of ``mask`` with each one's seed and options (or ``PARK``)."""
        mask = np.asarray(mask, dtype=bool)
        seeds = [seeds[i] if mask[i] else None for i in range(self.num_envs)]
        per_env = [options[i] if mask[i] else None for i in range(self.num_envs)]
        return self.reset(seed=seeds, options={"reset_mask": mask, "per_env": per_env})

    def park(self, mask):
        """Park the sub-envs of ``mask``: they are left out of every step until reset."""
        mask = np.asarray(mask, dtype=bool)
        return self.reset_sub_envs(mask, [None] * self.num_envs, [PARK] * self.num_envs)

    def step(self, user_actions):
        """Step every sub-env: the running ones with the controller's actions for ``user_actions``
        (one command per sub-env; a parked sub-env's is ignored)."""
        rows = np.flatnonzero(self._running)
        if not len(rows):
            raise IODAError("no sub-env is running: reset one before step()")
        if len(user_actions) != self.num_envs:
            raise IODAError(f"step takes one user command per sub-env ({self.num_envs}), got "
                            f"{len(user_actions)}")
        obs = np.stack([np.asarray(self._obs[i]) for i in rows])
        actions, infos, seconds = act_batch(self.controller, obs, [user_actions[i] for i in rows],
                                            [self.failures[i] for i in rows],
                                            batch_policy=self.batch_policy)
        space = self.env.single_action_space
        if self.clip:
            clipped = np.clip(actions, space.low, space.high)
            changed = (clipped != actions).any(axis=1)
            self.clipped_steps += int(changed.sum())
            actions = clipped
        else:
            outside = ((actions < space.low) | (actions > space.high)).any(axis=1)
            if outside.any():
                i = int(np.flatnonzero(outside)[0])
                raise IODAError(f"sub-env {int(rows[i])}: action {actions[i].tolist()} is outside the "
                                f"env's action bounds [{space.low.tolist()}, {space.high.tolist()}]; "
                                "pass clip=True to clip")
        full = np.zeros((self.num_envs, space.shape[0]), dtype=space.dtype)
        full[rows] = actions.astype(space.dtype)
        self.last_actions = full
        self.last_ioda_seconds = seconds
        obs_out, rewards, terminated, truncated, step_infos = self.env.step(full)
        raw = step_infos[RAW]
        ioda_infos = np.full(self.num_envs, None, dtype=object)
        for i, info in zip(rows, infos, strict=True):
            self._obs[i] = raw[i].obs
            ioda_infos[i] = info
        step_infos["ioda"] = ioda_infos
        return obs_out, rewards, terminated, truncated, step_infos


class _Running:
    """One episode in a sub-env: its trial and what it recorded so far (as run_episode does)."""

    def __init__(self, episode: int, trial: Trial, obs, info: dict[str, Any]):
        self.episode, self.trial, self.user = episode, trial, trial.user
        self.obs, self.info = obs, info
        self.shape = check_observation(obs, None, 0)
        self.observations, self.infos = [np.asarray(obs).copy()], [info]
        self.lists: dict[str, list] = {key: [] for key in (
            "users", "actions", "rewards", "ood", "score", "stopped", "index", "distance",
            "seconds", "deviation")}
        self.user.reset()

    @property
    def steps(self) -> int:
        return len(self.lists["users"])

    def record(self, u, action, reward, step: dict, seconds: float, deviation: float, obs,
               info) -> None:
        lists = self.lists
        lists["users"].append(u)
        lists["actions"].append(action)
        lists["rewards"].append(float(reward))
        lists["ood"].append(step["ood"])
        lists["score"].append(np.nan if step["score"] is None else step["score"])
        lists["stopped"].append(step["stopped"])
        lists["index"].append(step["index"])
        lists["distance"].append(step["distance"])
        lists["seconds"].append(seconds)
        lists["deviation"].append(deviation)
        self.observations.append(np.asarray(obs).copy())
        self.infos.append(info)
        self.obs, self.info = obs, info

    def finish(self, end: str, error: str, n_user: int, action_dim: int) -> Episode:
        lists = self.lists
        return Episode(
            observations=np.array(self.observations),
            user_actions=np.array(lists["users"], dtype=np.float64).reshape(-1, n_user),
            actions=np.array(lists["actions"], dtype=np.float64).reshape(-1, action_dim),
            rewards=np.array(lists["rewards"], dtype=np.float64),
            ood=np.array(lists["ood"], dtype=bool),
            detector_score=np.array(lists["score"], dtype=np.float64),
            stopped=np.array(lists["stopped"], dtype=bool),
            index=np.array(lists["index"], dtype=np.int64),
            distance=np.array(lists["distance"], dtype=np.float64),
            ioda_seconds=np.array(lists["seconds"], dtype=np.float64),
            deviation=np.array(lists["deviation"], dtype=np.float64),
            infos=self.infos, end=end, error=error)


def run_episodes(env: VectorPartitionedControl, trial_of: Callable[[int, int], Trial],
                 episodes: int, max_steps: int, *, expectation: UserExpectation | None = None,
                 on_end: Callable[[int, Trial, Episode, int], None] | None = None) -> list[Episode]:
    """Run ``episodes`` episodes, one per sub-env at a time: [ioda.run_episode][] in a vector env.

    Episode ``e`` starts in the first sub-env that is free, as ``trial_of(e, sub_env)``
    says (its user, reset seed and options, success predicate), and records what
    ``run_episode`` would: the same [Episode][ioda.core.episode.Episode], with the same
    ends and checks; its ``ioda_seconds`` are the batched step's time shared equally by
    the rows of each call. A sub-env with no episode left is parked.

    Args:
        env: the partitioned vector env.
        trial_of: ``(episode, sub_env) -> Trial``.
        episodes: how many episodes.
        max_steps: the step budget of each.
        expectation: the user's expected next state W, for the expectation deviation.
        on_end: ``(episode, trial, record, sub_env)``, called when an episode ends, before
            its sub-env is reset for the next one (a task's results may step that env).

    Returns:
        The episodes' records, in episode order.
    """
    if not isinstance(env, VectorPartitionedControl):
        raise IODAError(f"run_episodes needs the vector env wrapped in VectorPartitionedControl, "
                        f"got {type(env).__name__}")
    check_int("episodes", episodes, low=0)
    check_int("max_steps", max_steps, low=1)
    n = env.num_envs
    if episodes == 0:
        return []
    partition = env.controller.partition
    n_user, action_dim = len(partition.user_axes), partition.action_dim
    pending = iter(range(episodes))
    running: list[_Running | None] = [None] * n
    records: list[Episode | None] = [None] * episodes

    def start(slots) -> None:
        """The next episodes in ``slots`` (reset with their trials' seeds and options); the rest parked."""
        reset, park = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
        seeds, options, trials = [None] * n, [None] * n, {}
        for i in slots:
            episode = next(pending, None)
            if episode is None:
                park[i] = True
                continue
            trial = trial_of(episode, i)
            if not isinstance(trial.user, User):
                raise IODAError(f"run_episodes needs users that subclass ioda.User, got "
                                f"{type(trial.user).__name__} (episode {episode})")
            reset[i], seeds[i], options[i] = True, trial.reset_seed, trial.reset_options
            trials[i] = (episode, trial)
        if reset.any() or park.any():  # one reset: a sub-env never reset has no observation yet
            for i in np.flatnonzero(park):
                options[i] = PARK
            _, infos = env.reset_sub_envs(reset | park, seeds, options)
            for i, (episode, trial) in trials.items():
                raw = infos[RAW][i]
                running[i] = _Running(episode, trial, raw.obs, raw.info)

    start(range(n))
    commands = [None] * n
    while any(r is not None for r in running):
        active = [i for i in range(n) if running[i] is not None]
        for i in active:
            r = running[i]
            commands[i] = np.asarray(r.user.act(r.obs, r.info), dtype=np.float64).reshape(-1)
        _, rewards, terminated, truncated, infos = env.step(commands)
        share = env.last_ioda_seconds / len(active)
        ended = []
        for i in active:
            r, raw = running[i], infos[RAW][i]
            end, error = None, ""
            if "error" in raw.info:  # the simulation failed: this step's numbers mean nothing
                end, error = "error", str(raw.info["error"])
            else:
                check_observation(raw.obs, r.shape, r.steps + 1)
                u, step = commands[i], infos["ioda"][i]
                info = {**raw.info, "ioda": step}
                deviation = (np.nan if expectation is None
                             else expectation.deviation(r.obs, u, raw.obs))
                r.record(u, env.last_actions[i].copy(), rewards[i], step, share, deviation,
                         raw.obs, info)
                r.user.observe(raw.obs, info)
                if r.trial.succeeded is not None and r.trial.succeeded(raw.obs, info):
                    end = "success"
                elif terminated[i] or truncated[i]:
                    end = "terminated" if terminated[i] else "truncated"
                elif r.steps >= max_steps:
                    end = "max_steps"
            if end is not None:
                record = r.finish(end, error, n_user, action_dim)
                records[r.episode] = record
                running[i] = None
                if on_end is not None:
                    on_end(r.episode, r.trial, record, i)
                ended.append(i)
        if ended:
            start(ended)
    return records


def sub_setups(setup, n: int) -> list:
    """``n`` copies of a task's setup that share everything but the env and the failure predicate.

    The first is ``setup`` itself; each other holds a deep copy of ``(env, failure)``
    taken together (a predicate that reads its env reads its own copy), and shares the
    policy, the history and the rest. A policy that holds the env (it reads the env's
    state, as pour's replay of the watched carry does) cannot be batched over sub-envs
    and is refused.
    """
    check_int("n (sub-envs)", n, low=1)
    policy, env = setup.policy, setup.env
    held = vars(policy).values() if hasattr(policy, "__dict__") else ()
    if any(value is env or value is getattr(env, "unwrapped", env) for value in held):
        raise IODAError(f"the policy {type(policy).__name__} reads the env's state (it holds the "
                        "env), so one batched call cannot act for several sub-envs; run this "
                        "config one episode at a time (vector_envs=1)")
    out = [setup]
    for _ in range(n - 1):
        try:
            env_copy, failure_copy = copy.deepcopy((setup.env, setup.failure))
        except Exception as exc:  # noqa: BLE001 - any failure means the env cannot be copied
            raise IODAError(f"the env {type(setup.env).__name__} cannot be copied for a vector env "
                            f"({type(exc).__name__}: {exc}); run it with vector_envs=1") from exc
        sub = copy.copy(setup)
        sub.env, sub.failure = env_copy, failure_copy
        out.append(sub)
    return out
