"""Issue 24: a ragged list or a ``requires_grad`` tensor from the policy gave a numpy or
torch traceback; now an error that names the policy's output."""

import numpy as np
import pytest
import torch

import ioda


@pytest.mark.parametrize("output", [[[0.0], [0.1, 0.2]], torch.zeros(2, requires_grad=True)],
                         ids=["ragged", "requires_grad"])
def test_a_policy_output_that_is_no_array_is_an_error_naming_the_policy(output):
    ctrl = ioda.Controller(lambda obs: output, ioda.Partition([0], 2), "rl")
    with pytest.raises(ioda.IODAError, match=r"the policy's output is not an action array"):
        ctrl.act(np.zeros(2), np.array([0.1]))


def test_a_plain_policy_output_still_acts():
    ctrl = ioda.Controller(lambda obs: [0.0, 0.5], ioda.Partition([0], 2), "rl")
    action, _ = ctrl.act(np.zeros(2), np.array([0.1]))
    np.testing.assert_array_equal(action, [0.1, 0.5])
