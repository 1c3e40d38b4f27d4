"""Histories to and from local Minari datasets (all written under tmp_path, nothing fetched)."""

import subprocess
import sys

import numpy as np
import pytest

from ioda import History, IODAError
from ioda.core.synthetic import trajectories

minari = pytest.importorskip("minari")
gym = pytest.importorskip("gymnasium")
pytestmark = pytest.mark.filterwarnings("ignore::UserWarning:minari.*")


@pytest.fixture(autouse=True)
def datasets_root(tmp_path, monkeypatch):
    """Minari's local database lives in tmp_path, never in ~/.minari."""
    root = tmp_path / "minari"
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    return root


def walk(seed=0) -> History:
    """Three chained episodes with out-of-order, non-consecutive episode ids and actions."""
    h = trajectories(60, 3, steps=20, seed=seed)
    ids = np.array([7, 2, 9])[h.episode_ids]
    return History(h.states, ids, h.next_states, np.random.default_rng(seed).normal(size=(60, 2)))


def collect(dataset_id, lengths):
    """Random Pendulum rollouts through Minari's DataCollector; returns what was seen."""
    pytest.importorskip("jax")  # DataCollector's episode buffers need minari[create]
    env = minari.DataCollector(gym.make("Pendulum-v1"))
    seen = []
    for episode, steps in enumerate(lengths):
        obs, _ = env.reset(seed=episode)
        env.action_space.seed(episode)
        observations, actions = [obs], []
        for _ in range(steps):  # the next reset (or create_dataset) marks the episode truncated
            action = env.action_space.sample()
            obs, *_ = env.step(action)
            observations.append(obs)
            actions.append(action)
        seen.append((np.array(observations), np.array(actions)))
    return env.create_dataset(dataset_id, algorithm_name="random"), seen


def test_collected_dataset_becomes_a_history(datasets_root):
    dataset, seen = collect("test/pendulum-v0", [5, 8, 3])
    assert (datasets_root / "test" / "pendulum-v0").is_dir()
    assert all(episode.truncations[-1] for episode in dataset)
    for source in (dataset, "test/pendulum-v0"):
        h = History.from_minari(source)
        assert (len(h), h.dim, h.actions.shape, h.n_episodes) == (16, 3, (16, 1), 3)
        np.testing.assert_array_equal(h.episode_ids, np.repeat([0, 1, 2], [5, 8, 3]))
        for episode, (observations, actions) in enumerate(seen):
            rows = h.episode_ids == episode
            np.testing.assert_array_equal(h.states[rows], observations[:-1])
            np.testing.assert_array_equal(h.next_states[rows], observations[1:])
            np.testing.assert_array_equal(h.actions[rows], actions)


def test_round_trip_keeps_every_row_and_renumbers_episodes():
    h = walk()
    rewards, terminations = np.arange(60.0), np.zeros(60, bool)
    terminations[39] = True  # the second episode (id 2) ends by termination
    dataset = h.to_minari("ioda/walk-v0", rewards=rewards, terminations=terminations,
                          author="ioda tests")
    assert dataset.total_episodes == 3 and dataset.total_steps == 60
    back = History.from_minari("ioda/walk-v0")
    for field in ("states", "next_states", "actions"):
        np.testing.assert_array_equal(getattr(back, field), getattr(h, field))
    np.testing.assert_array_equal(back.episode_ids, np.repeat([0, 1, 2], 20))
    second = dataset[1]
    np.testing.assert_array_equal(second.rewards, rewards[20:40])
    assert second.terminations[-1] and not second.truncations[-1]
    assert dataset[0].truncations[-1] and not dataset[0].terminations.any()


def test_env_spaces_and_spec_are_recorded():
    h = trajectories(30, 3, steps=10)
    h = History(h.states, h.episode_ids, h.next_states, np.zeros((30, 1)))
    dataset = h.to_minari("ioda/pendulum-like-v0", env="Pendulum-v1")
    assert dataset.env_spec.id == "Pendulum-v1"
    assert dataset.observation_space == gym.make("Pendulum-v1").observation_space
    back = History.from_minari(dataset)
    np.testing.assert_allclose(back.states, h.states, rtol=1e-6)  # stored as the env's float32
    with pytest.raises(IODAError, match=r"the observation space must be a Box of shape \(2,\)"):
        History(h.states[:, :2], h.episode_ids, h.next_states[:, :2], h.actions).to_minari(
            "ioda/wrong-v0", env="Pendulum-v1")


def dict_dataset(dataset_id):
    space = gym.spaces.Dict({"pos": gym.spaces.Box(-1, 1, (2,)), "goal": gym.spaces.Box(-1, 1, (2,))})
    obs = {"pos": np.zeros((4, 2), np.float32), "goal": np.ones((4, 2), np.float32)}
    buffer = minari.data_collector.EpisodeBuffer(
        observations=obs, actions=np.zeros((3, 1), np.float32), rewards=np.zeros(3),
        terminations=np.zeros(3, bool), truncations=np.array([False, False, True]))
    return minari.create_dataset_from_buffers(
        dataset_id, [buffer], observation_space=space, action_space=gym.spaces.Box(-1, 1, (1,)))


def test_dict_observations_need_a_key():
    dataset = dict_dataset("test/dict-v0")
    with pytest.raises(IODAError, match=r"dict observations with keys \['goal', 'pos'\]; pick one "
                                        "with observation_key="):
        History.from_minari(dataset)
    goal = History.from_minari(dataset, observation_key="goal")
    np.testing.assert_array_equal(goal.states, np.ones((3, 2)))
    with pytest.raises(IODAError, match="observation_key 'vel' is not among"):
        History.from_minari(dataset, observation_key="vel")


def test_missing_local_dataset_is_named_with_how_to_list(datasets_root):
    with pytest.raises(IODAError, match=r"no local Minari dataset 'D4RL/door/human-v2' under .*"
                                        r"minari\.list_local_datasets\(\)"):
        History.from_minari("D4RL/door/human-v2")
    with pytest.raises(IODAError, match="takes a minari.MinariDataset or a local dataset id, got int"):
        History.from_minari(3)


def test_to_minari_refuses_what_minari_cannot_hold():
    h = walk()
    with pytest.raises(IODAError, match=r"lacks \['actions'\]"):
        History(h.states, h.episode_ids, h.next_states).to_minari("ioda/a-v0")
    with pytest.raises(IODAError, match=r"lacks \['next_states', 'actions'\]"):
        History(h.states).to_minari("ioda/a-v0")
    shuffled = History(h.states[::-1], h.episode_ids[::-1], h.next_states[::-1], h.actions[::-1])
    with pytest.raises(IODAError, match="episode 9 is not one chain: next_states of row 0 differs"):
        shuffled.to_minari("ioda/a-v0")
    early = np.zeros(60, bool)
    early[5] = True
    with pytest.raises(IODAError, match="episode 7 terminates at row 5, before its last row"):
        h.to_minari("ioda/a-v0", terminations=early)
    with pytest.raises(IODAError, match=r"rewards must have shape \(60,\)"):
        h.to_minari("ioda/a-v0", rewards=np.zeros(3))
    with pytest.raises(IODAError, match="'not an id!' is not a Minari dataset id"):
        h.to_minari("not an id!")
    assert minari.list_local_datasets() == {}  # none of the refusals left a dataset behind


def test_existing_dataset_is_not_overwritten():
    walk().to_minari("ioda/walk-v0")
    with pytest.raises(IODAError, match="a Minari dataset 'ioda/walk-v0' exists already"):
        walk(seed=1).to_minari("ioda/walk-v0")
    np.testing.assert_array_equal(History.from_minari("ioda/walk-v0").states, walk().states)


def test_import_ioda_does_not_import_minari():
    code = "import sys, ioda; assert 'minari' not in sys.modules, 'ioda imported minari'"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_metadata_without_spaces_is_refused_before_minari_runs_its_env_spec(datasets_root, tmp_path):
    """Issue 24: Minari makes the spaces a dataset lacks with ``gym.make(env_spec)``, which
    calls the spec's entry point; a crafted one ran ``os.mkdir`` during from_minari."""
    import json

    walk().to_minari("ioda/evil-v0")
    marker = tmp_path / "ran"
    metadata_path = datasets_root / "ioda" / "evil-v0" / "data" / "metadata.json"
    metadata = json.loads(metadata_path.read_text())
    del metadata["observation_space"]
    spec = gym.envs.registration.EnvSpec("Evil-v0", entry_point="os:mkdir", kwargs={"path": str(marker)})
    metadata["env_spec"] = spec.to_json()
    metadata_path.write_text(json.dumps(metadata))
    with pytest.raises(IODAError, match=r"observation_space in data/metadata.json; Minari would make"):
        History.from_minari("ioda/evil-v0")
    assert not marker.exists()


def test_oversized_or_malformed_metadata_is_refused(datasets_root):
    from ioda.core import minari_io

    walk().to_minari("ioda/big-v0")
    metadata_path = datasets_root / "ioda" / "big-v0" / "data" / "metadata.json"
    metadata_path.write_text("[" * 200_000 + "]" * 200_000)
    with pytest.raises(IODAError, match="is not JSON"):
        History.from_minari("ioda/big-v0")
    metadata_path.write_bytes(b" " * (minari_io.METADATA_LIMIT + 1))
    with pytest.raises(IODAError, match="is over"):
        History.from_minari("ioda/big-v0")
