import os

os.environ.setdefault("MUJOCO_GL", "egl")

import torch  # noqa: E402

# Two threads on a two-core machine make small torch updates far slower.
torch.set_num_threads(1)
