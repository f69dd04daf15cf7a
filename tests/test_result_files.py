"""Result files: exact round trip, saves that cannot collide, loads that check the file."""
import io
import json
import re
import struct
import threading
import zipfile

import numpy as np
import pytest

import flexexo as fx
from flexexo.sim.results import SimulationResult

ARRAYS = ("t", "x", "y", "tau", "tau_applied", "ref", "diag")
WIDTHS = {"x": 8, "y": 8, "tau": 2, "tau_applied": 2, "ref": 10, "diag": 4}


@pytest.fixture(scope="module")
def result():
    """A short real run: a PID holding a step, exact sensor, plain numpy loop."""
    p = fx.Params.paper()
    pid = fx.PID(2.0, 1.0, 0.1, Ts=0.01, gravity=p)
    ref = fx.Reference(fx.Step(0.1), fx.Constant(0.0))
    return fx.simulate(p, pid, ref, 0.2, method="python",
                       sensor=fx.Sensor(counts_per_rev=(4096,) * 4, noise_std=1e-4, seed=3))


def _synthetic(n, value, status="ok"):
    """A hand-made result of ``n`` samples whose every array entry is ``value``."""
    arrays = {"t": np.arange(n) * 0.01}
    arrays.update({k: np.full((n, w), float(value)) for k, w in WIDTHS.items()})
    return SimulationResult(**arrays, status=status, message=f"run {value}",
                            meta={"who": value, "nested": {"list": [1, 2.5, None]}})


def _assert_same(a, b):
    for k in ARRAYS:
        got, want = getattr(a, k), getattr(b, k)
        assert got.dtype == want.dtype == np.float64
        np.testing.assert_array_equal(got, want)
    # meta goes through JSON: tuples (e.g. counts_per_rev) come back as lists, as documented.
    assert (a.status, a.message, a.meta) == (b.status, b.message, json.loads(json.dumps(b.meta)))


def _names(folder):
    return sorted(p.name for p in folder.iterdir())


# --------------------------------------------------------------------------- save

def test_round_trip_is_exact(tmp_path, result):
    path = result.save(tmp_path / "run.npz")
    assert path == tmp_path / "run.npz"
    _assert_same(fx.load_result(path), result)
    assert _names(tmp_path) == ["run.npz"]


def test_file_records_format_version(tmp_path, result):
    path = result.save(tmp_path / "run.npz")
    with np.load(path, allow_pickle=False) as data:
        info = json.loads(str(data["meta_json"]))
    assert info["format"] == "flexexo.result/1"
    assert set(info) == {"format", "meta", "status", "message"}


def test_save_overwrites(tmp_path):
    path = tmp_path / "run.npz"
    _synthetic(3, 1.0).save(path)
    _synthetic(5, 2.0, status="diverged").save(path)
    _assert_same(fx.load_result(path), _synthetic(5, 2.0, status="diverged"))
    assert _names(tmp_path) == ["run.npz"]


def test_concurrent_saves_to_one_path_leave_one_complete_file(tmp_path):
    """Two writers race on one path while a reader keeps loading it.

    The old save wrote both to ``run.npz.part.npz``: one writer's rename found
    the temporary file gone, or renamed the other's half-written file.
    """
    path = tmp_path / "run.npz"
    runs = [_synthetic(400, 1.0), _synthetic(300, 2.0, status="diverged")]
    rounds = 25
    start = threading.Barrier(3)
    errors, seen = [], []
    writing = [True]

    def writer(res):
        try:
            start.wait()
            for _ in range(rounds):
                res.save(path)
        except BaseException as exc:  # reported below, not lost in the thread
            errors.append(exc)

    def reader():
        try:
            start.wait()
            while writing[0]:
                if path.exists():
                    seen.append(fx.load_result(path).meta["who"])
        except BaseException as exc:
            errors.append(exc)

    threads = [threading.Thread(target=writer, args=(r,)) for r in runs]
    threads.append(threading.Thread(target=reader))
    for th in threads:
        th.start()
    for th in threads[:2]:
        th.join()
    writing[0] = False
    threads[2].join()
    assert errors == []
    assert set(seen) <= {1.0, 2.0}        # every load saw one whole run, never a mixture
    back = fx.load_result(path)
    _assert_same(back, runs[0] if back.meta["who"] == 1.0 else runs[1])
    assert _names(tmp_path) == ["run.npz"]  # no temporary file left behind


def test_save_into_a_regular_file_names_the_target(tmp_path, result):
    (tmp_path / "folder").write_text("not a folder")
    target = tmp_path / "folder" / "run.npz"
    with pytest.raises(OSError) as info:
        result.save(target)
    assert info.value.filename == str(target)
    assert str(target) in str(info.value)
    assert ".part" not in str(info.value)
    assert _names(tmp_path) == ["folder"]
    assert (tmp_path / "folder").read_text() == "not a folder"


def test_save_onto_a_folder_removes_its_temporary_file(tmp_path, result):
    (tmp_path / "run.npz").mkdir()
    with pytest.raises(OSError) as info:
        result.save(tmp_path / "run.npz")
    assert info.value.filename == str(tmp_path / "run.npz")
    assert ".part" not in str(info.value)
    assert _names(tmp_path) == ["run.npz"] and (tmp_path / "run.npz").is_dir()


def test_failure_while_writing_removes_the_temporary_file(tmp_path, result, monkeypatch):
    def half_then_fail(file, **arrays):
        file.write(b"PK\x03\x04 half an archive")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savez", half_then_fail)
    with pytest.raises(OSError, match=re.escape(str(tmp_path / "run.npz"))) as info:
        result.save(tmp_path / "run.npz")
    assert info.value.errno == 28 and ".part" not in str(info.value)
    assert _names(tmp_path) == []


def test_interrupted_save_keeps_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / "run.npz"
    _synthetic(3, 1.0).save(path)

    def interrupted(file, **arrays):
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez", interrupted)
    with pytest.raises(KeyboardInterrupt):
        _synthetic(3, 2.0).save(path)
    monkeypatch.undo()
    _assert_same(fx.load_result(path), _synthetic(3, 1.0))
    assert _names(tmp_path) == ["run.npz"]


def test_save_rejects_meta_that_is_not_json(tmp_path):
    res = _synthetic(2, 1.0)
    res.meta["bad"] = object()
    with pytest.raises(ValueError, match="meta: expected JSON-serializable"):
        res.save(tmp_path / "run.npz")
    assert _names(tmp_path) == []


# --------------------------------------------------------------------------- load

def _good_payload(result):
    arrays = {k: getattr(result, k) for k in ARRAYS}
    info = {"format": "flexexo.result/1", "meta": result.meta, "status": result.status,
            "message": result.message}
    return arrays, info


def _write_npz(path, arrays, meta_json=None):
    extra = {} if meta_json is None else {"meta_json": np.array(meta_json)}
    np.savez(path, **arrays, **extra)
    return path


def _npz_with(tmp_path, result, drop=(), info_changes=None, drop_info=(), **arrays_changes):
    arrays, info = _good_payload(result)
    arrays.update(arrays_changes)
    for k in drop:
        arrays.pop(k)
    info.update(info_changes or {})
    for k in drop_info:
        info.pop(k)
    return _write_npz(tmp_path / "bad.npz", arrays, json.dumps(info))


def _good_bytes(tmp_path, result):
    return result.save(tmp_path / "good.npz").read_bytes()


BAD_FILES = {
    "empty": (lambda d, r: _bytes(d, b""), "is empty"),
    "text": (lambda d, r: _bytes(d, b"t,x\n0.0,1.0\n"), r"is not an NPZ \(zip\) archive"),
    "npy": (lambda d, r: _npy(d), r"is not an NPZ \(zip\) archive"),
    "truncated_half": (lambda d, r: _bytes(d, _good_bytes(d, r)[: len(_good_bytes(d, r)) // 2]),
                       "is truncated or corrupt"),
    "truncated_end": (lambda d, r: _bytes(d, _good_bytes(d, r)[:-30]), "is truncated or corrupt"),
    "truncated_start": (lambda d, r: _bytes(d, _good_bytes(d, r)[:200]), "is truncated or corrupt"),
    "foreign_npz": (lambda d, r: _write_npz(d / "bad.npz", {"a": np.zeros(3)}), "lacks the array"),
    "missing_x": (lambda d, r: _npz_with(d, r, drop=("x",)), r"lacks the array\(s\) \['x'\]"),
    "missing_meta_json": (lambda d, r: _write_npz(d / "bad.npz", _good_payload(r)[0]),
                          r"lacks the array\(s\) \['meta_json'\]"),
    "extra_array": (lambda d, r: _npz_with(d, r, extra=np.zeros(3)),
                    r"has unexpected array\(s\) \['extra'\]"),
    "x_wrong_shape": (lambda d, r: _npz_with(d, r, x=r.x[:, :7]), "array 'x' of shape"),
    "x_wrong_length": (lambda d, r: _npz_with(d, r, x=r.x[:-1]), "array 'x' of shape"),
    "t_2d": (lambda d, r: _npz_with(d, r, t=r.t[:, None]), r"array 't' of shape .*expected \(N,\)"),
    "tau_float32": (lambda d, r: _npz_with(d, r, tau=r.tau.astype(np.float32)),
                    "array 'tau' of dtype float32, expected float64"),
    "meta_json_not_json": (lambda d, r: _write_npz(d / "bad.npz", _good_payload(r)[0], "{"),
                           "meta_json that is not valid JSON"),
    "meta_json_too_deep": (lambda d, r: _write_npz(d / "bad.npz", _good_payload(r)[0],
                                                   "[" * 100_000), "meta_json that is not valid JSON"),
    "meta_json_a_list": (lambda d, r: _write_npz(d / "bad.npz", _good_payload(r)[0], "[1, 2]"),
                         "meta_json holding a JSON list"),
    "meta_json_numeric": (lambda d, r: _write_npz(d / "bad.npz", {**_good_payload(r)[0],
                                                                  "meta_json": np.zeros(())}),
                          "meta_json of dtype float64"),
    "no_status": (lambda d, r: _npz_with(d, r, drop_info=("status",)), r"missing \['status'\]"),
    "unknown_key": (lambda d, r: _npz_with(d, r, info_changes={"extra": 1}),
                    r"unexpected \['extra'\]"),
    "status_maybe": (lambda d, r: _npz_with(d, r, info_changes={"status": "maybe"}),
                     "has status 'maybe', expected 'ok', 'diverged' or 'lost'"),
    "meta_a_list": (lambda d, r: _npz_with(d, r, info_changes={"meta": [1]}),
                    "has meta of JSON type list"),
    "message_a_number": (lambda d, r: _npz_with(d, r, info_changes={"message": 3}),
                         "has message of JSON type int"),
    "format_99": (lambda d, r: _npz_with(d, r, info_changes={"format": "flexexo.result/99"}),
                  "has format 'flexexo.result/99', expected 'flexexo.result/1'"),
    "folder": (lambda d, r: _folder(d), "is not a regular file"),
    "missing_file": (lambda d, r: d / "nothing.npz", "does not exist"),
}


def _bytes(folder, data):
    path = folder / "bad.npz"
    path.write_bytes(data)
    return path


def _npy(folder):
    path = folder / "bad.npz"
    with open(path, "wb") as f:
        np.save(f, np.zeros(3))
    return path


def _folder(folder):
    (folder / "bad.npz").mkdir()
    return folder / "bad.npz"


@pytest.mark.parametrize("kind", sorted(BAD_FILES))
def test_bad_file_raises_one_value_error_naming_it(tmp_path, result, kind):
    make, problem = BAD_FILES[kind]
    path = make(tmp_path, result)
    with pytest.raises(ValueError) as info:
        fx.load_result(path)
    msg = str(info.value)
    assert msg.startswith("path: expected a result file written by SimulationResult.save, "
                          f"got {str(path)!r}, which "), msg
    assert re.search(problem, msg), msg


def test_corrupt_member_inside_a_complete_archive(tmp_path, result):
    """The central directory is intact but a member's bytes are damaged (CRC mismatch)."""
    data = bytearray(_good_bytes(tmp_path, result))
    with zipfile.ZipFile(io.BytesIO(bytes(data))) as z:
        info = z.getinfo("x.npy")
    local = info.header_offset  # local file header: 30 bytes, then its name and extra field
    name_len, extra_len = struct.unpack("<HH", data[local + 26:local + 30])
    start = local + 30 + name_len + extra_len + info.compress_size // 2
    data[start:start + 8] = bytes(255 - b for b in data[start:start + 8])
    path = _bytes(tmp_path, bytes(data))
    with pytest.raises(ValueError, match=re.escape(str(path)) + ".*array 'x' cannot be read"):
        fx.load_result(path)


def test_file_without_format_is_read_as_version_1(tmp_path, result):
    """Files written before the format tag existed still load."""
    path = _npz_with(tmp_path, result, drop_info=("format",))
    _assert_same(fx.load_result(path), result)


def test_result_with_no_samples_round_trips(tmp_path):
    res = _synthetic(0, 1.0, status="diverged")
    _assert_same(fx.load_result(res.save(tmp_path / "empty_run.npz")), res)


# --------------------------------------------------------------------------- load bounds

def test_a_file_that_would_inflate_past_the_bound_is_refused_before_inflating(tmp_path):
    n = 200_000  # 56 MB in memory, a few hundred kB compressed (constant arrays)
    plain = _synthetic(n, 1.0).save(tmp_path / "plain.npz")
    path = tmp_path / "big.npz"
    with zipfile.ZipFile(plain) as src, zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            dst.writestr(info.filename, src.read(info))
    assert path.stat().st_size < 2_000_000
    need = n * (1 + 2 * 8 + 2 * 2 + 10 + 4) * 8  # the float arrays; meta_json adds a little
    with pytest.raises(ValueError, match=rf"declares arrays of {need // 1000:,},\d{{3}} bytes, "
                                         rf"more than max_bytes = 10,000,000"):
        fx.load_result(path, max_bytes=10_000_000)
    _assert_same(fx.load_result(path), _synthetic(n, 1.0))  # the default bound reads it


def test_a_header_declaring_a_trillion_entries_is_refused_without_allocating(tmp_path):
    """A member whose .npy header claims 10¹² float64 but holds a few bytes."""
    good = _synthetic(3, 1.0).save(tmp_path / "good.npz")
    buf = io.BytesIO()
    with zipfile.ZipFile(good) as src, zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "x.npy":
                head = io.BytesIO()
                np.lib.format.write_array_header_1_0(
                    head, {"descr": "<f8", "fortran_order": False, "shape": (10 ** 12,)})
                data = head.getvalue() + b"\0" * 64
            dst.writestr(info.filename, data)
    path = tmp_path / "liar.npz"
    path.write_bytes(buf.getvalue())
    with pytest.raises(ValueError, match=r"declares arrays of 8,000,000,\d{3},\d{3} bytes"):
        fx.load_result(path)


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "1"])
def test_max_bytes_must_be_a_positive_integer(tmp_path, bad):
    path = _synthetic(3, 1.0).save(tmp_path / "r.npz")
    with pytest.raises(ValueError, match="max_bytes: expected a positive integer"):
        fx.load_result(path, max_bytes=bad)
