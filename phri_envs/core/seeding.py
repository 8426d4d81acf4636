"""Per-component random streams spawned from an episode's generator.

At every reset an env spawns one generator per component that draws (the scenario's random
family, the interface's noise, the depth sensing's noise; ``FaultInjection`` spawns its own
after them) from the env's ``np_random`` with NumPy's ``SeedSequence.spawn``: the children
are independent streams, and spawning does not draw from ``np_random``. So one component's
draws never shift another's, and episode k+1's streams (the next children) do not depend on
how many draws episode k made. Same seed, same streams.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["spawn_generators"]


def spawn_generators(np_random: np.random.Generator, names: Sequence[str]
                     ) -> dict[str, np.random.Generator]:
    """One generator per name, spawned from ``np_random``'s seed sequence (in ``names``'
    order: the same names in the same order give the same streams).

    A generator without a seed sequence (one built from a bare state) cannot spawn; its
    children are then seeded from draws of ``np_random`` itself.
    """
    seed_seq = getattr(np_random.bit_generator, "seed_seq", None)
    if isinstance(seed_seq, np.random.SeedSequence):
        children = [np.random.Generator(type(np_random.bit_generator)(s))
                    for s in seed_seq.spawn(len(names))]
    else:
        children = [np.random.default_rng(int(s))
                    for s in np_random.integers(0, 2**63, size=len(names))]
    return dict(zip(names, children, strict=True))
