"""Private random generators that follow the model's seed without consuming numpy's global stream.

SB3 seeds numpy's global generator from the model's ``seed`` before it builds the replay buffer
and wraps the env. A component that drew its own seed from that stream (``np.random.randint``)
would shift every later global draw, so ``SAC(seed=0)`` with it would no longer reproduce
``SAC(seed=0)`` without it. :func:`make_generator` instead derives the seed from the global
generator's current STATE, which it reads but does not advance: runs with the same model seed get
the same private stream, and the global stream is left exactly as it was.
"""

from __future__ import annotations

import numpy as np


def make_generator(seed: int | None = None) -> np.random.Generator:
    """A ``numpy.random.Generator``: from ``seed`` if given, else derived from (not drawn from) the
    state of numpy's global generator.

    :param seed: an explicit seed, or None
    """
    if seed is not None:
        return np.random.default_rng(seed)
    _, keys, position, *_ = np.random.get_state()
    return np.random.default_rng([int(position), *np.asarray(keys, dtype=np.uint32).tolist()])
