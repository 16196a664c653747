"""Basin maps in Zarr stores (herdkit.roa.zarrstore): exact round trips, xarray coordinates, chunk checksums,
no partial output, resume after an interruption, a corrupted chunk recomputed."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import zarr

import herdkit as hk
from herdkit.cli import main
from herdkit.roa import adaptive as A
from herdkit.roa.zarrstore import ZarrMapWriter, load_basin, save_basin_zarr

SPIRAL = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0)
CIRCLE = hk.HerdingParams(k=1.0, omega=1.0, R=2.0, k1=0.0)
EXTENT = (-2.0, 2.0, -1.5, 2.5)  # not square, not centred: x and y coordinates differ
W1 = dict(kappa=1.0, psi0=0.0, extent=EXTENT, t_final=100.0)
ARRAYS = ("labels", "times", "status", "n_steps", "n_rhs")


@pytest.fixture(scope="module")
def w1_64():
    """W1 (the paper's follower basin, spiral law) at 64², coarse 8, whole (one tile)."""
    return hk.adaptive_basin(SPIRAL, "follower", grid=64, coarse=8, **W1)


def _assert_same_map(a, b, masks=True):
    for name in ARRAYS + (("integrated", "unresolved") if masks else ()):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape, name
        np.testing.assert_array_equal(x, y, err_msg=name)  # NaN == NaN for the inferred cells' times
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.y, b.y)
    assert (a.case, a.kappa, a.psi0, a.extent, a.basin_label, a.t_final) == (
        b.case, b.kappa, b.psi0, b.extent, b.basin_label, b.t_final)
    assert a.params == b.params and a.equilibria == b.equilibria


def _chunk_files(path: Path, name: str):
    return sorted(p for p in (path / name / "c").rglob("*") if p.is_file())


def test_zarr_round_trip_is_exact(tmp_path, w1_64):
    path = save_basin_zarr(w1_64, tmp_path / "w1.zarr", chunk=24, command="herdkit basin --test")
    back = load_basin(path)
    assert isinstance(back, hk.AdaptiveBasinResult)
    _assert_same_map(w1_64, back)
    assert back.labels.dtype == np.int8 and back.times.dtype == np.float32
    assert back.fraction == w1_64.fraction and back.info["integrated_fraction"] == w1_64.info["integrated_fraction"]
    assert back.info["seed"] == 0 and back.info["coarse"] == 8
    assert len(_chunk_files(path, "labels")) == 9  # 64 = 24 + 24 + 16 per side: 3 × 3 chunks
    # a brute-force map too (no masks): labels int8 on disk, every array read back in its own dtype
    ref = hk.basin(CIRCLE, "circle", grid=20, t_final=60.0)
    path = save_basin_zarr(ref, tmp_path / "circle.zarr", chunk=8)
    assert zarr.open_group(str(path), mode="r")["labels"].dtype == np.int8
    back = load_basin(path)
    assert type(back) is hk.BasinResult
    _assert_same_map(ref, back, masks=False)


def test_npz_round_trip_keeps_the_adaptive_masks(tmp_path, w1_64):
    w1_64.save(tmp_path / "w1.npz")
    back = load_basin(tmp_path / "w1.npz")
    assert isinstance(back, hk.AdaptiveBasinResult)
    _assert_same_map(w1_64, back)
    assert hk.AdaptiveBasinResult.load(tmp_path / "w1.npz").integrated.sum() == w1_64.integrated.sum()


def test_xarray_opens_a_labelled_array_on_the_cell_centres(tmp_path, w1_64):
    path = save_basin_zarr(w1_64, tmp_path / "w1.zarr", chunk=32, command="herdkit basin --out w1.zarr")
    ds = xr.open_zarr(path)
    lab = ds["labels"]
    assert lab.dims == ("y", "x") and lab.dtype == np.int8
    # cell centres typed out: xmin + (j + 1/2) (xmax - xmin) / N, the same for y
    n = 64
    xs = [EXTENT[0] + (j + 0.5) * (EXTENT[1] - EXTENT[0]) / n for j in range(n)]
    ys = [EXTENT[2] + (i + 0.5) * (EXTENT[3] - EXTENT[2]) / n for i in range(n)]
    np.testing.assert_allclose(lab["x"].values, xs, rtol=0, atol=1e-15)
    np.testing.assert_allclose(lab["y"].values, ys, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(lab.values, w1_64.labels)
    # a point's label by coordinates: row = y, column = x
    assert int(lab.sel(x=xs[5], y=ys[40]).values) == int(w1_64.labels[40, 5])
    assert set(ds.data_vars) >= {"labels", "times", "status", "integrated", "unresolved"}
    meta = ds.attrs["herdkit"]
    assert meta["complete"] is True and meta["version"] == hk.__version__ and meta["seed"] == 0
    assert meta["command"] == "herdkit basin --out w1.zarr"
    assert meta["parameters"] == SPIRAL.to_dict() and meta["model"] == hk.model.as_model(SPIRAL).to_dict()
    assert meta["case"] == "follower" and meta["extent"] == list(EXTENT)


def test_chunk_checksums_are_the_sha256_of_the_chunk_bytes(tmp_path, w1_64):
    path = save_basin_zarr(w1_64, tmp_path / "w1.zarr", chunk=32)
    records = zarr.open_group(str(path), mode="r").attrs["herdkit_chunks"]
    assert sorted(records) == ["0.0", "0.1", "1.0", "1.1"]
    for key, rec in records.items():
        a, b = key.split(".")
        for name in ("labels", "times", "integrated"):
            data = (path / name / "c" / a / b).read_bytes()
            assert rec["sha256"][name] == hashlib.sha256(data).hexdigest()


def test_an_altered_chunk_is_detected_on_load(tmp_path, w1_64):
    path = save_basin_zarr(w1_64, tmp_path / "w1.zarr", chunk=32)
    f = path / "labels" / "c" / "1" / "0"
    data = bytearray(f.read_bytes())
    data[len(data) // 2] ^= 0x01  # one bit flipped on disk
    f.write_bytes(bytes(data))
    with pytest.raises(ValueError, match=r"chunk\(s\) 1\.0 do not match their SHA-256"):
        load_basin(path)
    (path / "x" / "c" / "0").write_bytes(np.zeros(64).tobytes())  # a coordinate array replaced
    with pytest.raises(ValueError, match="x"):
        load_basin(path)


def test_a_chunk_without_a_record_is_refused_on_load(tmp_path, w1_64):
    # a chunk whose record and files are gone reads back as Zarr's fill value 0, i.e. equilibrium 0 (the basin):
    # a complete store must hold a record for each of its 2 × 2 chunks (64 cells, chunks of 32)
    path = save_basin_zarr(w1_64, tmp_path / "w1.zarr", chunk=32)
    group = zarr.open_group(str(path), mode="r+")
    records = dict(group.attrs["herdkit_chunks"])
    del records["0.1"]
    group.attrs["herdkit_chunks"] = records
    for name in group.attrs["herdkit"]["arrays"]:
        (path / name / "c" / "0" / "1").unlink(missing_ok=True)  # an all-False mask chunk has no file
    from herdkit.roa.zarrstore import _consolidate

    _consolidate(path)  # (as the store does: without zarr's warning about consolidated metadata)
    with pytest.raises(ValueError, match=r"chunk\(s\) 0\.1 do not match their SHA-256 checksum or have none"):
        load_basin(path)


def test_an_interrupted_save_leaves_nothing(tmp_path, w1_64, monkeypatch):
    real = ZarrMapWriter.write
    calls = []

    def write(self, key, arrays, counts):
        calls.append(key)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(self, key, arrays, counts)

    monkeypatch.setattr(ZarrMapWriter, "write", write)
    with pytest.raises(KeyboardInterrupt):
        save_basin_zarr(w1_64, tmp_path / "w1.zarr", chunk=16)
    assert list(tmp_path.iterdir()) == []  # no store and no temporary folder
    # an existing map is replaced only by a complete one
    monkeypatch.setattr(ZarrMapWriter, "write", real)
    save_basin_zarr(w1_64, tmp_path / "w1.zarr", chunk=16)
    monkeypatch.setattr(ZarrMapWriter, "write", write)
    calls.clear()
    with pytest.raises(KeyboardInterrupt):
        save_basin_zarr(w1_64, tmp_path / "w1.zarr", chunk=8)
    assert [p.name for p in tmp_path.iterdir()] == ["w1.zarr"]
    _assert_same_map(load_basin(tmp_path / "w1.zarr"), w1_64)


def _counting_refine(monkeypatch, stop_after=None):
    """Count the tiles refined; raise KeyboardInterrupt at tile ``stop_after`` (an interruption)."""
    real = A._refine
    calls = []

    def refine(*a, **k):
        calls.append(k["origin"])
        if stop_after is not None and len(calls) == stop_after:
            raise KeyboardInterrupt
        return real(*a, **k)

    monkeypatch.setattr(A, "_refine", refine)
    return calls


STORE_RUN = dict(grid=64, coarse=8, tile=16, halo=16, **W1)  # 4 × 4 tiles of 16², halo 2 coarse strides


@pytest.fixture(scope="module")
def whole():
    return hk.adaptive_basin(SPIRAL, "follower", **STORE_RUN)


def test_interrupted_store_run_is_unfinished_and_resumes_to_the_same_map(tmp_path, monkeypatch, whole):
    store = tmp_path / "w1.zarr"
    calls = _counting_refine(monkeypatch, stop_after=7)
    with pytest.raises(KeyboardInterrupt):
        hk.adaptive_basin(SPIRAL, "follower", store=store, **STORE_RUN)
    assert len(calls) == 7  # 6 tiles finished
    with pytest.raises(ValueError, match=r"unfinished map \(6 chunks written\).*resume"):
        load_basin(store)
    with pytest.raises(ValueError, match="already holds 6 finished chunks.*resume"):
        hk.adaptive_basin(SPIRAL, "follower", store=store, **STORE_RUN)
    with pytest.raises(ValueError, match="differs in t_final"):
        hk.adaptive_basin(SPIRAL, "follower", store=store, resume=True, **{**STORE_RUN, "t_final": 90.0})
    calls = _counting_refine(monkeypatch)
    res = hk.adaptive_basin(SPIRAL, "follower", store=store, resume=True, **STORE_RUN)
    assert len(calls) == 16 - 6 and res.info["tiles_reused"] == 6
    _assert_same_map(res, whole)
    _assert_same_map(load_basin(store), whole)
    for k in ("integrated_fraction", "verified_samples", "random_samples", "verification_disagreements"):
        assert res.info[k] == whole.info[k]
    assert xr.open_zarr(store)["labels"].shape == (64, 64)


def test_a_corrupted_chunk_is_recomputed_on_resume(tmp_path, monkeypatch, whole):
    store = tmp_path / "w1.zarr"
    calls = _counting_refine(monkeypatch, stop_after=9)
    with pytest.raises(KeyboardInterrupt):
        hk.adaptive_basin(SPIRAL, "follower", store=store, **STORE_RUN)
    f = store / "times" / "c" / "0" / "2"  # a finished tile's times, one byte altered
    data = bytearray(f.read_bytes())
    data[-1] ^= 0xFF
    f.write_bytes(bytes(data))
    calls = _counting_refine(monkeypatch)
    res = hk.adaptive_basin(SPIRAL, "follower", store=store, resume=True, **STORE_RUN)
    assert (0, 16) in calls  # the altered tile (row 0, columns 32..47: window from column 16) was recomputed
    assert len(calls) == 16 - 8 + 1 and res.info["tiles_reused"] == 7
    _assert_same_map(load_basin(store), whole)


def test_store_refuses_other_folders(tmp_path):
    (tmp_path / "mine.zarr").mkdir()
    (tmp_path / "mine.zarr" / "notes.txt").write_text("x")
    with pytest.raises(ValueError, match="holds no herdkit basin map"):
        hk.adaptive_basin(SPIRAL, "follower", store=tmp_path / "mine.zarr", **STORE_RUN)
    with pytest.raises(ValueError, match="must end in .zarr"):
        hk.adaptive_basin(SPIRAL, "follower", store=tmp_path / "map.npz", **STORE_RUN)
    with pytest.raises(ValueError, match="`resume` needs a `store`"):
        hk.adaptive_basin(SPIRAL, "follower", resume=True, **STORE_RUN)
    assert (tmp_path / "mine.zarr" / "notes.txt").read_text() == "x"


def test_cli_out_zarr_by_suffix(tmp_path, capsys, monkeypatch):
    out = tmp_path / "map.zarr"
    argv = ["basin", "--case", "circle", "--k1", "0", "--omega", "1", "--grid", "32", "--t-final", "60",
            "--adaptive", "--coarse", "8", "--out", str(out), "--json", "--no-progress"]
    monkeypatch.setattr("sys.argv", ["herdkit", *argv])  # the command line recorded as provenance
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out)
    res = load_basin(out)
    assert res.fraction == summary["fraction"] and res.integrated is not None
    meta = xr.open_zarr(out).attrs["herdkit"]
    assert meta["command"] == "herdkit " + " ".join(argv) and meta["complete"]


def test_cli_adaptive_store_resume_and_refusals(tmp_path, capsys):
    base = ["basin", "--case", "circle", "--k1", "0", "--omega", "1", "--grid", "32", "--t-final", "60",
            "--adaptive", "--coarse", "8", "--no-progress", "--json"]
    store = tmp_path / "s.zarr"
    assert main(base + ["--store", str(store)]) == 0
    first = json.loads(capsys.readouterr().out)
    assert main(base + ["--store", str(store)]) == 2  # a finished store is not overwritten
    assert "--resume" in capsys.readouterr().err
    assert main(base + ["--store", str(store), "--resume"]) == 0  # nothing to recompute
    assert json.loads(capsys.readouterr().out)["fraction"] == first["fraction"] == load_basin(store).fraction
    for extra, words in ((["--processes", "2"], "--processes"), (["--tile", "16"], "--tile"),
                         (["--tile", "128"], "--tile"),  # the sweep's default value, given: refused as well
                         (["--resume"], "--store F.zarr"), (["--out", str(tmp_path / "m.txt")], ".npz or .zarr"),
                         (["--store", str(tmp_path / "d")], ".zarr")):
        assert main(base + extra) == 2, extra
        err = capsys.readouterr().err
        assert words in err and "Traceback" not in err
    # a grid too large for brute force says to add --adaptive, before any work
    assert main(["basin", "--grid", "16384", "--no-progress"]) == 2
    assert "add --adaptive" in capsys.readouterr().err
    # 20480² adaptive: 6.25 GiB of map + a 4609² window at 100 bytes per cell > 8 GiB; --tile is refused with
    # --adaptive, so the refusal does not suggest it
    assert main(["basin", "--adaptive", "--grid", "20480", "--coarse", "320", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "would need about 8.2 GiB" in err and "--tile" not in err and "Traceback" not in err


def test_brute_force_tiles_into_zarr_resume_to_hk_basin(tmp_path, monkeypatch):
    import sys

    from herdkit.roa import zarrstore as Z

    B = sys.modules["herdkit.roa.basin"]  # (herdkit.roa.basin the attribute is the function)

    kw = dict(grid=24, t_final=60.0)
    ref = hk.basin(CIRCLE, "circle", **kw)
    real = B.label_points
    calls = []

    def label(*a, **k):
        calls.append(len(a[3]))
        if len(calls) == 4:
            raise KeyboardInterrupt
        return real(*a, **k)

    monkeypatch.setattr(B, "label_points", label)
    store = tmp_path / "bf.zarr"
    with pytest.raises(KeyboardInterrupt):
        Z.basin_zarr(CIRCLE, "circle", store=store, tile=10, **kw)  # 3 × 3 tiles of at most 10²
    assert calls == [100, 100, 40, 100]  # the first row of tiles (10, 10, 4 columns) finished, then interrupted
    with pytest.raises(ValueError, match="unfinished map"):
        load_basin(store)
    calls.clear()
    monkeypatch.setattr(B, "label_points", lambda *a, **k: (calls.append(len(a[3])), real(*a, **k))[1])
    res = Z.basin_zarr(CIRCLE, "circle", store=store, tile=10, resume=True, **kw)
    assert res.info["tiles_reused"] == 3 and sum(calls) == 24 * 24 - 240
    for got in (res, load_basin(store)):  # the brute-force map exactly, dtypes included
        _assert_same_map(ref, got, masks=False)
    assert xr.open_zarr(store)["labels"].dtype == np.int8


def test_cli_brute_force_store_zarr(tmp_path, capsys):
    store = tmp_path / "bf.zarr"
    base = ["basin", "--case", "circle", "--k1", "0", "--omega", "1", "--grid", "16", "--t-final", "60",
            "--no-progress", "--json", "--store", str(store), "--tile", "8"]
    assert main(base) == 0
    out = json.loads(capsys.readouterr().out)
    assert load_basin(store).fraction == out["fraction"] == hk.basin(CIRCLE, "circle", grid=16, t_final=60.0).fraction
    assert main(base + ["--processes", "2"]) == 2
    assert "--processes" in capsys.readouterr().err
    # an explicit --tile equal to the sweep's default 128 is used (it was taken for "not given": 1024-cell tiles)
    big = ["basin", "--case", "circle", "--k1", "0", "--omega", "1", "--grid", "256", "--t-final", "1",
           "--no-progress", "--json", "--store", str(tmp_path / "t128.zarr"), "--tile", "128"]
    assert main(big) == 0
    capsys.readouterr()
    assert zarr.open_array(str(tmp_path / "t128.zarr" / "labels"), mode="r").chunks == (128, 128)
    # without a store or an executor --tile did nothing: refused, not ignored
    assert main(base[:-4]) == 0 and main(base[:-4] + ["--tile", "8"]) == 2
    err = capsys.readouterr().err
    assert "`--tile` only applies with --store" in err and "Traceback" not in err


def test_extreme_chunk_and_bad_paths_are_refused_or_handled(tmp_path):
    ref = hk.basin(CIRCLE, "circle", grid=12, t_final=60.0)
    # a chunk far beyond the 12-cell map (10^12 cells a side would be a 10^24-cell chunk): one 12 × 12 chunk
    path = save_basin_zarr(ref, tmp_path / "big.zarr", chunk=10**12)
    assert zarr.open_array(str(path / "labels"), mode="r").chunks == (12, 12)
    np.testing.assert_array_equal(load_basin(path).labels, ref.labels)
    # a path that is no saved map, or no path at all: one sentence naming the argument
    other = tmp_path / "notes.txt"
    other.write_text("not a map")
    with pytest.raises(ValueError, match=r"`path` must end in \.npz or \.zarr"):
        load_basin(other)
    with pytest.raises(TypeError, match="`result` must be a BasinResult"):
        save_basin_zarr(ref.labels, tmp_path / "labels.zarr")  # bare labels: no cell centres, no metadata
    assert not (tmp_path / "labels.zarr").exists()
    with pytest.raises(TypeError, match="`store` must be a path ending in .zarr"):
        hk.adaptive_basin(CIRCLE, "circle", grid=16, coarse=8, t_final=60.0, store=5)


def test_altered_metadata_is_refused_on_load(tmp_path, w1_64):
    path = save_basin_zarr(w1_64, tmp_path / "w1.zarr", chunk=32)
    assert load_basin(path).extent == EXTENT
    root = path / "zarr.json"
    meta = json.loads(root.read_text())
    assert meta["attributes"]["herdkit"]["extent"] == list(EXTENT)
    meta["attributes"]["herdkit"]["extent"] = [-2.0, 2.0, -1.5, 2.25]  # one number of what the map is, edited
    root.write_text(json.dumps(meta))
    with pytest.raises(ValueError, match=r"herdkit metadata \(zarr.json\) does not match its SHA-256"):
        load_basin(path)


def test_altered_array_shapes_are_refused_on_load(tmp_path):
    # the arrays' Zarr metadata (here their shape, halved) is outside the checksums: the shapes must match the
    # 16 x 16 cell centres and the recorded grid, or the store would load as half a map
    ref = hk.basin(CIRCLE, "circle", grid=16, t_final=60.0)
    path = save_basin_zarr(ref, tmp_path / "c.zarr", chunk=8)
    root = json.loads((path / "zarr.json").read_text())
    for name in ARRAYS:
        root["consolidated_metadata"]["metadata"][name]["shape"] = [8, 16]
        meta = json.loads((path / name / "zarr.json").read_text())
        meta["shape"] = [8, 16]
        (path / name / "zarr.json").write_text(json.dumps(meta))
    (path / "zarr.json").write_text(json.dumps(root))
    with pytest.raises(ValueError, match=r"shapes \[\(8, 16\)\] do not match its 16 x 16 cell centres"):
        load_basin(path)


def test_altered_label_dtype_is_refused_on_load(tmp_path):
    # labels are int8 on disk; read as uint8 the escaped label −2 would be 254, an equilibrium index
    ref = hk.basin(CIRCLE, "circle", grid=16, t_final=60.0)
    assert (ref.labels == -2).any()
    path = save_basin_zarr(ref, tmp_path / "c.zarr", chunk=8)
    root = json.loads((path / "zarr.json").read_text())
    root["consolidated_metadata"]["metadata"]["labels"]["data_type"] = "uint8"
    (path / "zarr.json").write_text(json.dumps(root))
    meta = json.loads((path / "labels" / "zarr.json").read_text())
    meta["data_type"] = "uint8"
    (path / "labels" / "zarr.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="array\\(s\\) labels have dtype uint8, not the int8 written"):
        load_basin(path)
