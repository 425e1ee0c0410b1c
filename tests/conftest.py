import numpy as np
import pytest

import hooke


@pytest.fixture
def spring_pair():
    """A pinned particle and a free one 1 m below it, joined by one undamped spring."""

    def make(k=100.0, m=1.0, stretch=0.1, gravity=(0.0, 0.0, 0.0), damping=0.0, law="linear"):
        b = hooke.ModelBuilder(gravity=gravity, spring_law=law)
        a = b.add_particle((0, 0, 0), mass=m)
        c = b.add_particle((0, -(1.0 + stretch), 0), mass=m)
        b.fix(a)
        b.add_spring(a, c, stiffness=k, damping=damping, rest_length=1.0)
        return b.build()

    return make


def _random_network(n=40, springs=120, seed=0):
    rng = np.random.default_rng(seed)
    b = hooke.ModelBuilder(gravity=(0, 0, 0))
    b.add_particles(rng.uniform(-1, 1, (n, 3)), masses=rng.uniform(0.5, 2.0, n))
    pairs = []
    while len(pairs) < springs:
        i, j = rng.integers(0, n, 2)
        if i != j:
            pairs.append((i, j))
    pairs = np.array(pairs)
    b.add_springs(pairs, stiffness=rng.uniform(10, 100, springs), damping=rng.uniform(0, 1, springs))
    return b.build(), rng.normal(0, 0.5, (n, 3))


@pytest.fixture
def random_network():
    """A free random network (no gravity, nothing pinned) and random initial velocities."""
    return _random_network
