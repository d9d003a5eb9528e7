"""The statistics of the results tables and the experiments: one place for each interval.

  wilson             Wilson score interval of a proportion k / n
  scene_bootstrap    mean over all scenes' values, interval from resampling whole scenes
  pooled_bootstrap   interval of sum(k) / sum(n), resampling scenes (k, n)
  within_bootstrap   interval of the mean of all values, resampling within each scene

The bootstraps are percentile intervals (2.5 %, 97.5 %) from seeded generators: the same rows
give the same intervals.
"""

from __future__ import annotations

import math

import numpy as np

BOOT = 2000  # bootstrap resamples


def wilson(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval (95 % by default) of a proportion k / n; (nan, nan) for n = 0."""
    if n <= 0:
        return float("nan"), float("nan")
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, centre - half), min(1.0, centre + half)


def scene_bootstrap(per_scene: dict, rng, boot: int = BOOT):
    """Mean of the values of all scenes (`per_scene`: scene -> list of values, one per episode)
    and a 95 % percentile interval from resampling whole scenes with replacement (a scene's
    seeds stay together: they share its objects). (None, None, None) without values."""
    scenes = [k for k, v in per_scene.items() if len(v)]
    if not scenes:
        return None, None, None
    sums = np.array([np.sum(per_scene[k]) for k in scenes], float)
    counts = np.array([len(per_scene[k]) for k in scenes], float)
    mean = float(sums.sum() / counts.sum())
    pick = rng.integers(0, len(scenes), size=(boot, len(scenes)))
    means = sums[pick].sum(1) / counts[pick].sum(1)
    lo, hi = np.percentile(means, [2.5, 97.5])
    return mean, float(lo), float(hi)


def pooled_bootstrap(per_scene: list[tuple[int, int]], rng, boot: int = BOOT):
    """95 % percentile interval of sum(k) / sum(n) resampling scenes (k, n) with replacement."""
    k = np.array([a for a, _ in per_scene], float)
    n = np.array([b for _, b in per_scene], float)
    pick = rng.integers(0, len(per_scene), size=(boot, len(per_scene)))
    nn = n[pick].sum(1)
    rate = np.where(nn > 0, k[pick].sum(1) / np.maximum(nn, 1), np.nan)
    lo, hi = np.nanpercentile(rate, [2.5, 97.5])
    return float(lo), float(hi)


def within_bootstrap(values_by_scene: list[np.ndarray], rng: np.random.Generator,
                     n: int = BOOT):
    """95 % interval of the mean of all values, resampling runs within each scene."""
    means = np.empty(n)
    total = sum(len(v) for v in values_by_scene)
    for b in range(n):
        means[b] = sum(v[rng.integers(0, len(v), len(v))].sum() for v in values_by_scene) / total
    return np.percentile(means, [2.5, 97.5])
