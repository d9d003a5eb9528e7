"""`mjxgrasp.npzfile`: the one `.npz` writer and reader (JSON header + arrays, atomic).

Oracles: NumPy's own `np.load` (arrays and dtypes as written, the header's JSON as stored) and
the bytes on disk (an interrupted write leaves the old file as it was, and no temporary file).
Every committed `.npz` of the repository is read through `npzfile.read` and compared with
`np.load`'s arrays, and each kind through its own loader."""

import json
import numpy as np
import pytest

from mjxgrasp import npzfile
from tests.helpers import ROOT

COMMITTED = sorted(p for d in ("mjxgrasp", "results", "tests") for p in (ROOT / d).rglob("*.npz"))


def _arrays():
    rng = np.random.default_rng(0)
    return {"f32": rng.standard_normal((4, 3)).astype(np.float32),
            "i8": np.arange(5, dtype=np.int8), "flag": np.array([True, False]), "name": np.str_("cup"), "scalar": np.float64(2.5),
            "empty": np.zeros((0, 3))}


def _same(a: dict, b: dict):
    assert sorted(a) == sorted(b)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
        assert np.asarray(a[k]).dtype == np.asarray(b[k]).dtype and np.shape(a[k]) == np.shape(b[k])


@pytest.mark.parametrize("compress", [True, False])
def test_round_trip_against_numpy(tmp_path, compress):
    header = {"format": "test.x", "version": 3, "meta": {"scene": "cup", "seeds": [0, 1]}}
    path = npzfile.write(tmp_path / "m.model", _arrays(), header, compress=compress)
    assert path == tmp_path / "m.model"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.model"]  # no ".npz" appended
    arrays, back = npzfile.read(path, "a test file")
    _same(arrays, _arrays())
    assert back == header
    with np.load(path, allow_pickle=False) as z:  # the layout as NumPy sees it
        assert json.loads(str(z["header"])) == header and "header" not in arrays
        _same({k: z[k] for k in z.files if k != "header"}, _arrays())
    npzfile.check(path, back, "test.x", (2, 3), "a test file")


def test_interrupted_write_keeps_the_old_file(tmp_path, monkeypatch):
    path = npzfile.write(tmp_path / "a.npz", {"x": np.arange(3)}, {"format": "t", "version": 1})
    before = path.read_bytes()

    def broken(f, **arrays):
        f.write(b"PK\x03\x04 half a file")
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez_compressed", broken)
    with pytest.raises(KeyboardInterrupt):
        npzfile.write(path, {"x": np.arange(1000)}, {"format": "t", "version": 2})
    assert path.read_bytes() == before and [p.name for p in tmp_path.iterdir()] == ["a.npz"]


@pytest.mark.parametrize("arrays, header, match", [
    ({"o": np.array([{"a": 1}], dtype=object)}, {"format": "t", "version": 1}, "object arrays"),
    ({"header": np.zeros(2)}, {"format": "t", "version": 1}, "header"),
    ({"x": np.zeros(2)}, {"version": 1}, "format"),
    ({"x": np.zeros(2)}, {"format": "t", "version": 1, "bad": np.zeros(2)}, "JSON"),
])
def test_write_refuses_bad_input_and_writes_nothing(tmp_path, arrays, header, match):
    with pytest.raises(ValueError, match=match):
        npzfile.write(tmp_path / "bad.npz", arrays, header)
    assert list(tmp_path.iterdir()) == []


def test_read_names_the_file_and_the_problem(tmp_path):
    with pytest.raises(ValueError, match="missing.npz: not a test file"):
        npzfile.read(tmp_path / "missing.npz", "a test file")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="junk.npz: not a test file"):
        npzfile.read(junk, "a test file")
    one = tmp_path / "one.npz"
    with open(one, "wb") as f:
        np.save(f, np.zeros(3))
    with pytest.raises(ValueError, match="one.npz.*single .npy"):
        npzfile.read(one, "a test file")
    pickled = tmp_path / "pickled.npz"
    np.savez(pickled, o=np.array([{"a": 1}], dtype=object))  # NumPy would pickle it
    with pytest.raises(ValueError, match="pickled.npz.*object arrays are refused"):
        npzfile.read(pickled, "a test file")
    bad_header = tmp_path / "bad_header.npz"
    np.savez(bad_header, header=np.array("[1, 2]"), x=np.zeros(1))
    with pytest.raises(ValueError, match="bad_header.npz: its header is not a JSON object"):
        npzfile.read(bad_header, "a test file")


def test_files_from_before_the_header(tmp_path):
    """0-d metadata arrays of a file without a header become its header (`legacy`)."""
    old = tmp_path / "old.npz"
    np.savez_compressed(old, code=np.arange(4, dtype=np.int8), scene=np.str_("cup"),
                        seed=np.int64(2), other=np.float64(1.0))
    arrays, header = npzfile.read(old, "an archive", legacy=("scene", "seed", "backend"))
    assert header == {"scene": "cup", "seed": 2} and isinstance(header["seed"], int)
    assert sorted(arrays) == ["code", "other"]
    assert npzfile.read(old, "an archive")[1] == {}  # no legacy names: the arrays as stored
    with pytest.raises(ValueError, match="old.npz: no header"):
        npzfile.check(old, header, "t", 1, "an archive")


def test_check_refuses_another_format_or_version(tmp_path):
    with pytest.raises(ValueError, match="format 'x' version 1; a model is format 't' version 2"):
        npzfile.check(tmp_path / "m.npz", {"format": "x", "version": 1}, "t", 2, "a model")
    with pytest.raises(ValueError, match="version 1; a model is format 't' version 2 or 3"):
        npzfile.check(tmp_path / "m.npz", {"format": "t", "version": 1}, "t", (2, 3), "a model")


def test_every_committed_npz_reads_through_the_one_reader():
    assert len(COMMITTED) >= 10  # the archives, models and caches under results/ and mjxgrasp/
    for path in COMMITTED:
        arrays, header = npzfile.read(path, "a committed file")
        with np.load(path, allow_pickle=False) as z:
            raw = {k: z[k] for k in z.files}
        want = json.loads(str(raw.pop("header"))) if "header" in raw else {}
        assert header == want, path
        _same(arrays, raw)


def test_committed_files_read_by_their_own_loaders():
    from mjxgrasp.reflex import ranking
    from mjxgrasp.pipelines.erg import load_full
    from mjxgrasp.ivc import svm

    full = sorted((ROOT / "results" / "erg" / "full").glob("*.s0.npz"))
    assert len(full) == 4
    for path in full:
        d = load_full(path)
        with np.load(path, allow_pickle=False) as z:  # written before the header: 0-d arrays
            assert (d["scene"], d["seed"], d["backend"]) == (str(z["scene"]), int(z["seed"]),
                                                             str(z["backend"]))
            assert d["primitives"].n == z["prim_position"].shape[0]
            np.testing.assert_array_equal(d["code"], z["code"])
    model, meta = ranking.load(ROOT / "mjxgrasp" / "data" / "ranking.npz")
    assert meta["rows"] > 0 and model.w1.shape[0] == len(ranking.FEATURES)
    grasp_model = svm.load_grasp_model(ROOT / "mjxgrasp" / "ivc" / "data" / "grasp_svm.npz")
    assert grasp_model.svm.n_features == grasp_model.features.n_features
    regroup = sorted((ROOT / "results" / "erg" / "variation" / "regroup").glob("*.npz"))
    assert regroup
    for path in regroup:
        arrays, header = npzfile.read(path, "a regroup archive", legacy=("seconds", "verified"))
        assert header["verified"] >= 0 and header["seconds"] >= 0
        assert arrays["pair_i"].shape == arrays["code"].shape
