import os

os.environ.setdefault("MUJOCO_GL", "egl")

import torch

# Small networks on a 2-core machine: one intra-op thread avoids oversubscription stalls.
torch.set_num_threads(1)
