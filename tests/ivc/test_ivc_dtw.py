"""DTW in JAX (mjxgrasp.ivc.dtw) against dtw-python and dtaidistance as oracles.

Every JAX call goes through one padded shape per step pattern (a batch of B pairs padded to
L1 x L2), so the whole file compiles about ten programs."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mjxgrasp.ivc.dtw import DTWResult, dtw, dtw_batch, dtw_cyclic, dtw_cyclic_batch

dtwpy = pytest.importorskip("dtw")  # dtw-python (test-only oracle)
dtai = pytest.importorskip("dtaidistance.dtw")

B, L1, L2 = 4, 20, 40
PAD = 1e6  # padding cells hold garbage: it must not matter


def _pad(costs):
    """Up to B cost matrices -> padded (B, L1, L2) batch and prefix masks."""
    c = np.full((B, L1, L2), PAD, np.float32)
    m1, m2 = np.zeros((B, L1), bool), np.zeros((B, L2), bool)
    for k, x in enumerate(costs):
        n1, n2 = x.shape
        c[k, :n1, :n2], m1[k, :n1], m2[k, :n2] = x, True, True
    for k in range(len(costs), B):  # unused rows: a 1x1 dummy
        c[k, 0, 0], m1[k, 0], m2[k, 0] = 0.0, True, True
    return jnp.asarray(c), jnp.asarray(m1), jnp.asarray(m2)


def _run(costs, step, open_begin=False, open_end=False) -> list[DTWResult]:
    r = dtw_batch(*_pad(costs), step=step, open_begin=open_begin, open_end=open_end)
    return [jax.tree_util.tree_map(lambda a, k=k: np.asarray(a[k]), r) for k in range(len(costs))]


def _path(r: DTWResult) -> np.ndarray:
    return np.asarray(r.path)[: int(r.path_length)]


def _oracle(cost, step, open_begin=False, open_end=False):
    pat = {"symmetric1": dtwpy.symmetric1, "symmetric2": dtwpy.symmetric2, "asymmetric": dtwpy.asymmetric}[step]
    return dtwpy.dtw(np.asarray(cost, np.float64), step_pattern=pat, open_begin=open_begin, open_end=open_end)


def test_classic_and_random_symmetric1_match_dtaidistance():
    s1 = np.array([0, 0, 1, 2, 1, 0, 1, 0, 0], np.float64)  # dtaidistance's example: sqrt(2)
    s2 = np.array([0, 1, 2, 0, 0, 0, 0, 0, 0], np.float64)
    rng = np.random.default_rng(0)
    seqs = [(s1, s2)] + [(rng.normal(size=15 + k), rng.normal(size=30 + k)) for k in range(3)]
    res = _run([(a[:, None] - b[None]) ** 2 for a, b in seqs], "symmetric1")
    for k, ((a, b), r) in enumerate(zip(seqs, res)):
        assert np.sqrt(float(r.distance)) == pytest.approx(dtai.distance(a, b), rel=1e-5)
        if k:  # random floats: no ties, so the path is unique
            np.testing.assert_array_equal(_path(r), np.array(dtai.warping_path(a, b)))


@pytest.mark.parametrize("step,open_begin,open_end", [
    ("symmetric1", False, False), ("symmetric2", False, True),
    ("asymmetric", False, False), ("asymmetric", False, True), ("asymmetric", True, True),
    ("asymmetric", True, False),
])
def test_patterns_and_open_ends_match_dtw_python(step, open_begin, open_end):
    rng = np.random.default_rng(7)
    costs = []
    for _ in range(B):
        n1 = int(rng.integers(10, L1 + 1))
        n2 = int(rng.integers(n1, min(2 * n1 - 1, L2) + 1))  # asymmetric fixed ends: n2 <= 2 n1 - 1
        costs.append((np.abs(rng.normal(size=(n1, 1)) - rng.normal(size=(1, n2)))
                      + 0.1 * rng.random((n1, n2))).astype(np.float32))
    for cost, r in zip(costs, _run(costs, step, open_begin, open_end)):
        o = _oracle(cost, step, open_begin, open_end)
        assert float(r.distance) == pytest.approx(o.distance, rel=1e-5)
        if step != "symmetric1":
            assert float(r.normalized) == pytest.approx(o.normalizedDistance, rel=1e-5)
        np.testing.assert_array_equal(_path(r), np.stack([o.index1, o.index2], 1))
        assert np.all(np.asarray(r.path)[int(r.path_length):] == -1)
        assert np.all(r.partner[cost.shape[0]:] == -1)
        if step == "asymmetric":
            np.testing.assert_array_equal(r.partner[: cost.shape[0]], o.index2)  # one per query sample


def test_subsequence_finds_the_embedded_query():
    rng = np.random.default_rng(3)
    ref = rng.normal(size=L2)
    q = ref[11:31]
    (r,) = _run([(q[:, None] - ref[None]) ** 2], "asymmetric", True, True)
    assert int(r.start) == 11 and int(r.end) == 30
    np.testing.assert_array_equal(r.partner, np.arange(11, 31))


def test_padded_batch_equals_unbatched():
    c, m1, m2 = _pad([np.random.default_rng(k).random((8 + 3 * k, 12 + 7 * k)).astype(np.float32) for k in range(B)])
    rb = dtw_batch(c, m1, m2, step="asymmetric", open_begin=True, open_end=True)
    for k in range(B):
        rk = dtw(c[k], m1[k], m2[k], step="asymmetric", open_begin=True, open_end=True)
        for f in ("distance", "normalized", "path", "path_length", "partner", "start", "end"):
            np.testing.assert_array_equal(np.asarray(getattr(rb, f)[k]), np.asarray(getattr(rk, f)), err_msg=f)


def _closed_curve(n, rng):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = 1 + 0.3 * np.sin(3 * t + rng.uniform(0, 6)) + 0.1 * rng.normal(size=n)
    return np.stack([r * np.cos(t), r * np.sin(t)], 1)


def _sqdist(a, b):
    return np.sum((a[:, None] - b[None]) ** 2, -1).astype(np.float32)


def test_cyclic_recovers_rotation_and_bounds_the_rotations():
    rng = np.random.default_rng(5)
    ref = _closed_curve(20, rng)
    q = np.roll(ref, -13, axis=0)  # q[i] = ref[i + 13]
    pairs = [(q, ref)] + [(_closed_curve(18, rng), _closed_curve(22, rng)) for _ in range(2)]
    costs = [_sqdist(a, b) for a, b in pairs]
    costs.append(costs[1])  # the same pair, not cyclic
    c, m1, m2 = _pad(costs)
    r = dtw_cyclic_batch(c, m1, m2, jnp.array([True, True, True, False]))
    assert float(r.distance[0]) == pytest.approx(0.0, abs=1e-5)
    np.testing.assert_array_equal(np.asarray(r.partner[0, :20]), (np.arange(20) + 13) % 20)
    for k in (1, 2):  # never worse than the best rotation with fixed ends (dtw-python)
        best = min(_oracle(np.roll(costs[k], -s, axis=1), "asymmetric").distance for s in range(22))
        assert float(r.distance[k]) <= best * (1 + 1e-5)
        assert np.all((np.asarray(r.partner[k, :18]) >= 0) & (np.asarray(r.partner[k, :18]) < 22))
    o = _oracle(costs[3], "asymmetric", True, True)  # cyclic=False: subsequence alignment
    assert float(r.distance[3]) == pytest.approx(o.distance, rel=1e-5)
    np.testing.assert_array_equal(np.asarray(r.partner[3, :18]), o.index2)
    # the single-pair form agrees with the batch
    r1 = dtw_cyclic(c[1], m1[1], m2[1], True)
    np.testing.assert_array_equal(np.asarray(r1.partner), np.asarray(r.partner[1]))


def test_no_recompilation_on_same_shapes():
    rng = np.random.default_rng(0)
    cyc = jnp.array([True, False, True, False])
    for _ in range(2):  # warm (the cyclic test may have compiled it already)
        jax.block_until_ready(dtw_cyclic_batch(*_pad([rng.random((9, 17)).astype(np.float32)]), cyc))
    n = dtw_cyclic_batch._cache_size()
    for _ in range(2):
        jax.block_until_ready(dtw_cyclic_batch(*_pad([rng.random((12, 30)).astype(np.float32)]), cyc))
    assert dtw_cyclic_batch._cache_size() == n
    n = dtw_batch._cache_size()
    _run([rng.random((5, 6)).astype(np.float32)], "asymmetric", True, True)
    _run([rng.random((7, 9)).astype(np.float32)], "asymmetric", True, True)
    assert dtw_batch._cache_size() <= n + 1


def test_forbidden_cells_and_errors():
    cost = np.ones((5, 5), np.float32)
    cost[2, :] = np.inf  # a whole row forbidden: no path
    (r,) = _run([cost], "symmetric1")
    assert np.isinf(float(r.distance))
    with pytest.raises(ValueError, match="step must be"):
        dtw(cost, step="itakura")
    with pytest.raises(ValueError, match="open_begin"):
        dtw(cost, open_begin=True)
    with pytest.raises(ValueError, match="open_end"):
        dtw(cost, open_end=True)
    with pytest.raises(ValueError, match="matrix"):
        dtw(np.ones(5))
    with pytest.raises(ValueError, match="masks"):
        dtw(np.ones((3, 4)), np.ones(4, bool))
