"""Test helper: run ``sb3_skewfit ARGS`` and SIGKILL the process half-way through one kind of
checkpoint write, as a machine that stops mid-save would.

Usage: python kill_during_write.py KIND CALL ARGS...  (KIND: replay_buffer, vae, model or marker;
the process dies during the CALL-th write of that kind, leaving half of the bytes written)
"""

import os
import signal
import sys

import torch
from stable_baselines3.common import base_class, off_policy_algorithm

from sb3_skewfit import checkpoints
from sb3_skewfit.cli import main


def die_after_half(path):
    with open(path, "r+b") as f:
        f.truncate(os.path.getsize(path) // 2)
    os.kill(os.getpid(), signal.SIGKILL)


def dying(kind, call, write, is_target=lambda *a: True):
    calls = 0

    def wrapped(*args, **kwargs):
        nonlocal calls
        result = write(*args, **kwargs)
        if is_target(*args):
            calls += 1
            if calls == call:
                target = args[0] if kind != "vae" else args[1]
                if hasattr(target, "flush"):  # a file object (torch.save)
                    target.flush()
                    target.truncate(target.tell() // 2)
                    os.kill(os.getpid(), signal.SIGKILL)
                die_after_half(str(target))
        return result

    return wrapped


if __name__ == "__main__":
    kind, call, args = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
    if kind == "replay_buffer":
        off_policy_algorithm.save_to_pkl = dying(kind, call, off_policy_algorithm.save_to_pkl)
    elif kind == "model":
        base_class.save_to_zip_file = dying(kind, call, base_class.save_to_zip_file)
    elif kind == "marker":
        checkpoints._write_json = dying(kind, call, checkpoints._write_json)
    elif kind == "vae":
        is_vae = lambda obj, *rest: isinstance(obj, dict) and "state_dict" in obj and "config" in obj  # noqa: E731
        torch.save = dying(kind, call, torch.save, is_vae)
    else:
        raise SystemExit(f"unknown kind {kind!r}")
    sys.exit(main(args))
