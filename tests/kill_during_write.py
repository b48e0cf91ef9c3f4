"""Test helper: run ``sb3_skewfit ARGS`` and SIGKILL the process half-way through one kind of
write, as a machine that stops mid-save would; or (``--full``) make that write fail for lack of
room, as a full disk would.

Usage: python kill_during_write.py [--full] KIND CALL ARGS...  (KIND: replay_buffer, vae, model or
marker; the process dies during the CALL-th write of that kind, leaving half of the bytes written;
with ``--full`` the file-size limit drops to 0 just before that write, which then fails with
EFBIG, "File too large", from the kernel)
"""

import os
import resource
import signal
import sys

import torch
from stable_baselines3.common import base_class, off_policy_algorithm

from sb3_skewfit import checkpoint_files
from sb3_skewfit.zoo.cli import main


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


def out_of_room(kind, call, write, is_target=lambda *a: True):
    calls = 0

    def wrapped(*args, **kwargs):
        nonlocal calls
        if is_target(*args):
            calls += 1
            if calls == call:
                resource.setrlimit(resource.RLIMIT_FSIZE, (0, resource.RLIM_INFINITY))
        return write(*args, **kwargs)

    return wrapped


if __name__ == "__main__":
    full = sys.argv[1] == "--full"
    rest = sys.argv[2:] if full else sys.argv[1:]
    kind, call, args = rest[0], int(rest[1]), rest[2:]
    wrap = out_of_room if full else dying
    if kind == "replay_buffer":
        off_policy_algorithm.save_to_pkl = wrap(kind, call, off_policy_algorithm.save_to_pkl)
    elif kind == "model":
        base_class.save_to_zip_file = wrap(kind, call, base_class.save_to_zip_file)
    elif kind == "marker":
        checkpoint_files._write_json = wrap(kind, call, checkpoint_files._write_json)
    elif kind == "vae":
        is_vae = lambda obj, *rest: isinstance(obj, dict) and "state_dict" in obj and "config" in obj  # noqa: E731
        torch.save = wrap(kind, call, torch.save, is_vae)
    else:
        raise SystemExit(f"unknown kind {kind!r}")
    sys.exit(main(args))
