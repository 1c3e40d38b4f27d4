import os

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import torch  # noqa: E402

# Two threads on a two-core machine make small torch updates far slower.
torch.set_num_threads(1)


class Line(gym.Env):
    """A point on a plane: the action moves it by a tenth of itself."""

    observation_space = gym.spaces.Box(-10.0, 10.0, (2,), dtype=np.float64)
    action_space = gym.spaces.Box(-1.0, 1.0, (2,), dtype=np.float64)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.s = np.zeros(2)
        return self.s.copy(), {}

    def step(self, action):
        self.s = self.s + 0.1 * np.asarray(action)
        return self.s.copy(), 0.0, False, False, {}


@pytest.fixture
def line_env():
    """Make a `Line` under partitioned control: the user drives axis 0, an `rl` policy
    pushes axis 1 by 0.25; ``line_env(clip=False)`` refuses out-of-bounds actions."""
    import ioda

    def make(clip=True):
        controller = ioda.Controller(lambda obs: np.array([0.0, 0.25]), ioda.Partition([0], 2), "rl")
        return ioda.PartitionedControl(Line(), controller, clip=clip)

    return make


@pytest.fixture
def random_states():
    """``random_states(n=200, dim=3, seed=0)``: standard normal states, seeded."""

    def states(n=200, dim=3, seed=0):
        return np.random.default_rng(seed).normal(size=(n, dim))

    return states


@pytest.fixture
def tampered_npz():
    """``tampered_npz(path, **changes)``: rewrite the .npz at `path` with some arrays replaced."""

    def tampered(path, **changes):
        with np.load(path) as data:
            arrays = {key: data[key] for key in data.files}
        arrays.update({key: np.asarray(value) for key, value in changes.items()})
        np.savez(path, **arrays)
        return path

    return tampered
