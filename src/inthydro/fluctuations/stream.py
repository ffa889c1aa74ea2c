"""The random stream of a fluctuating run: a numpy Generator on the PCG64 bit generator, seeded
by ``fluctuations.seed``, its state written as JSON text with every output frame
(:mod:`inthydro.io.netcdf`) and restored by a restart, which then draws the same numbers as the
uninterrupted run (docs/theory.md §13)."""
from __future__ import annotations

import json

import numpy as np

BIT_GENERATOR = "PCG64"


def generator(seed):
    """The Generator of a run with ``fluctuations.seed = seed``."""
    return np.random.Generator(np.random.PCG64(seed))


def state_text(rng):
    """The state of ``rng``'s bit generator as JSON text (128-bit integers written exactly)."""
    return json.dumps(rng.bit_generator.state, sort_keys=True)


def restore(rng, text):
    """Set ``rng`` to the state :func:`state_text` wrote; a state of another bit generator or
    one that is not JSON is refused."""
    try:
        state = json.loads(text)
    except (TypeError, ValueError):
        raise ValueError(f"random_state={text!r:.60}: not the JSON state of a random stream") from None
    if not isinstance(state, dict) or state.get("bit_generator") != BIT_GENERATOR:
        raise ValueError(f"random_state={text!r:.60}: not the state of a {BIT_GENERATOR} stream")
    rng.bit_generator.state = state
    return rng
