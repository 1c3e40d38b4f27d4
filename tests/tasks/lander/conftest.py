"""A small lander actor and history for the task's tests, made here (no shipped files needed)."""

import numpy as np
import pytest
from omegaconf import OmegaConf

from ioda.tasks.lander.history import collect_history
from ioda.tasks.lander.policy import save_actor
from ioda.tasks.lander.task import Lander
from ioda.tasks.lander.train import heuristic_main


def descend(obs):
    """Gymnasium's heuristic main engine aimed at the ground: it lands with the training pilot."""
    return np.array([heuristic_main(obs)])


@pytest.fixture(scope="session")
def lander_files(tmp_path_factory):
    """``(actor.npz, history.npz)``: a seeded random 8-16-1 actor, and 12 heuristic pad landings."""
    tmp = tmp_path_factory.mktemp("lander")
    rng = np.random.default_rng(0)
    arrays = {"hidden0_weight": rng.normal(size=(16, 8)) * 0.3, "hidden0_bias": np.zeros(16),
              "mu_weight": rng.normal(size=(1, 16)) * 0.3, "mu_bias": np.full(1, 0.3)}
    actor = save_actor(arrays, tmp / "actor.npz", [-1.0], [1.0])
    history = collect_history(descend, n_rollouts=12).save(tmp / "history.npz")
    return actor, history


@pytest.fixture(scope="session")
def lander_cfg(lander_files):
    """``cfg(**keys)``: the lander's task.yaml with the test files and ``keys`` set."""
    actor, history = lander_files

    def make(**keys):
        node = OmegaConf.load(Lander.conf_dir / "task.yaml")
        return OmegaConf.merge(node, {"policy": str(actor), "history": str(history), **keys})

    return make
