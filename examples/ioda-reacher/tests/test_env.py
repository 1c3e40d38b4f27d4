"""The partitioned reacher env passes gymnasium's env checker under each condition."""

import ioda
import pytest
from gymnasium.utils.env_checker import check_env

from ioda_reacher.task import Reacher


# The checker's advice does not apply: the env is wrapped by design (the wrapper is what
# is checked), and Reacher's observations are unbounded.
@pytest.mark.filterwarnings("ignore:.*different from the unwrapped version")
@pytest.mark.filterwarnings("ignore:.*Box observation space m")
@pytest.mark.parametrize("condition", ["rl", "stop", "ioda"])
def test_partitioned_reacher_passes_check_env(cfg_of, condition):
    setup = Reacher().setup(cfg_of().task)
    step = ioda.build(setup.history, detector="knn", metric="l1", search="kdtree")
    controller = ioda.Controller(setup.policy, setup.partition, condition, ioda=step,
                                 failure=setup.failure)
    env = ioda.PartitionedControl(setup.env, controller)
    check_env(env, skip_render_check=True)
    assert env.action_space.shape == (1,)
