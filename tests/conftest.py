"""Shared test helpers: random primitive sets from a seeded numpy Generator."""

import numpy as np

from mjxgrasp.io import make_primitives


def random_primitives(rng: np.random.Generator, n: int, extent: float = 0.2, k: int = 0,
                      viewpoint=(0.0, 0.0, 1.0)):
    """n random primitives in a cube of half-size `extent` m, random unit directions, random
    2D parents in a 640 x 480 image, random colours; neighbors (n, k) random or -1."""
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    nb = rng.integers(-1, n, size=(n, k)) if k else None
    return make_primitives(
        position=rng.uniform(-extent, extent, (n, 3)), direction=d,
        phase=rng.uniform(-np.pi, np.pi, n), color=rng.random((n, 3, 3)),
        xy=rng.uniform(0, 640, (n, 2)) * [1.0, 0.75], theta=rng.uniform(0, np.pi, n),
        neighbors=nb, viewpoint=viewpoint)
