"""The lander's policy files: the actor alone in a plain .npz, loaded without unpickling."""

import numpy as np
import pytest

import ioda
from ioda.core.sac_critic import SACCritic
from ioda.tasks.lander.policy import (
    MainEngine,
    MainEngineCritic,
    critic_path_of,
    load_actor,
    load_critic,
    save_actor,
    save_critic,
)


def arrays(seed=0):
    rng = np.random.default_rng(seed)
    return {"hidden0_weight": rng.normal(size=(16, 8)), "hidden0_bias": rng.normal(size=16),
            "mu_weight": rng.normal(size=(1, 16)), "mu_bias": rng.normal(size=1)}


def test_an_actor_round_trips_and_matches_its_forward_pass(tmp_path):
    a = arrays()
    actor = load_actor(save_actor(a, tmp_path / "actor.npz", [-1.0], [1.0]))
    obs = np.random.default_rng(1).normal(size=(5, 8))
    h = np.maximum(obs @ a["hidden0_weight"].T + a["hidden0_bias"], 0)
    expected = np.tanh(h @ a["mu_weight"].T + a["mu_bias"])
    np.testing.assert_allclose(actor(obs), expected, atol=1e-5)


def test_a_pickled_or_incomplete_file_is_refused(tmp_path):
    bad = tmp_path / "pickled.npz"
    np.savez(bad, mu_weight=np.array([object()], dtype=object))
    with pytest.raises(ioda.IODAError, match="not a readable actor file"):
        load_actor(bad)
    partial = tmp_path / "partial.npz"
    np.savez(partial, mu_weight=np.zeros((1, 8)))
    with pytest.raises(ioda.IODAError, match="lacks.*action_high"):
        load_actor(partial)
    with pytest.raises(ioda.IODAError, match=r"\.npz"):
        save_actor(arrays(), tmp_path / "actor.zip", [-1.0], [1.0])


def test_the_main_engine_policy_leaves_the_side_engines_to_the_user(tmp_path):
    policy = MainEngine(load_actor(save_actor(arrays(), tmp_path / "a.npz", [-1.0], [1.0])))
    one, many = policy(np.ones(8)), policy(np.ones((3, 8)))
    assert one.shape == (2,) and many.shape == (3, 2)
    assert one[1] == 0.0 and np.all(many[:, 1] == 0.0) and many[0, 0] == pytest.approx(one[0])


def test_a_critic_round_trips_and_values_the_main_engine_alone(tmp_path):
    rng = np.random.default_rng(2)
    nets = [[(rng.normal(size=(16, 9)), rng.normal(size=16)), (rng.normal(size=(1, 16)), rng.normal(size=1))]
            for _ in range(2)]
    critic = SACCritic(nets, [-1.0], [1.0])
    path = critic_path_of(tmp_path / "actor.npz")
    assert path.name == "actor_critic.npz"
    loaded = load_critic(save_critic(critic, path))
    obs, main = rng.normal(size=(5, 8)), rng.uniform(-1, 1, size=(5, 1))
    np.testing.assert_array_equal(loaded(obs, main), critic(obs, main))
    full = np.concatenate([main, rng.uniform(-1, 1, size=(5, 1))], axis=1)  # the user's axis differs
    np.testing.assert_array_equal(MainEngineCritic(loaded)(obs, full), critic(obs, main))
    np.savez(tmp_path / "bad.npz", q0_layer0_weight=np.zeros((1, 9)))
    with pytest.raises(ioda.IODAError, match="not a critic file: it lacks"):
        load_critic(tmp_path / "bad.npz")


@pytest.mark.slow
def test_the_training_and_history_commands_run_end_to_end(tmp_path):
    from ioda.tasks.lander.history import collect_history
    from ioda.tasks.lander.train import heuristic_main, train

    summary = train(0, tmp_path / "actor.npz", steps=300, eval_freq=300, eval_episodes=1,
                    progress=False)
    assert summary["steps"] == 300 and (tmp_path / "actor.json").is_file()
    assert load_critic(tmp_path / "actor_critic.npz")(np.zeros((1, 8)), np.zeros((1, 1))).shape == (1,)
    actor = load_actor(tmp_path / "actor.npz")
    assert actor.obs_dim == 8 and actor.action_dim == 1

    history = collect_history(lambda obs: np.array([heuristic_main(obs)]), n_rollouts=2)
    assert history.n_episodes == 2 and history.actions.shape == (len(history), 2)
    assert np.abs(history.actions[:, 1]).max() > 0  # the pilot's side commands are recorded
