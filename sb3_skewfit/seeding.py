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


#: The key that separates the evaluation stream from the training stream of one seed.
EVALUATION_STREAM = 0x5EED_E7A1


def evaluation_seed(seed: int | None) -> int | None:
    """The seed of the evaluation envs of a run seeded ``seed``: an independent stream.

    rl_zoo3 seeds the training env and the evaluation env with the same seed, and the goal envs
    draw their goals from one generator whose draws do not depend on the actions, so the
    evaluation goals would be the goals of the first training episodes. This seed comes from
    ``numpy.random.SeedSequence([EVALUATION_STREAM, seed])``, whose output for one seed is
    statistically independent of the stream ``seed`` itself starts (and of every other seed's).

    :param seed: the run's seed; None (unseeded) stays None
    :return: a seed in ``[0, 2**31)``
    """
    if seed is None:
        return None
    return int(np.random.SeedSequence([EVALUATION_STREAM, int(seed)]).generate_state(1, dtype=np.uint32)[0] >> 1)
