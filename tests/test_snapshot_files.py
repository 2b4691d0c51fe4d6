"""Damaged, foreign and hostile snapshot files; atomic save (issue 7).

Every bad file must be answered by ``restart`` with a clear message (SessionError from a
SnapshotError), leave the session as it was, and never unpickle or evaluate anything.
"""
import io
import os
import pickle
import subprocess
import sys
import textwrap
import zipfile

import numpy as np
import pytest

from trubal.engine import snapshot
from trubal.engine.simulation import Simulation
from trubal.engine.snapshot import SnapshotError
from trubal.session import Options, Session, SessionError

from helpers import random_assembly, run_in_children

TRIED = []


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    d = tmp_path_factory.mktemp("snap")
    sim = random_assembly(n=30, width=30.0, cycles=200)
    path = d / "good.sav"
    sim.save(str(path))
    return path.read_bytes()


@pytest.fixture(scope="module", autouse=True)
def report():
    yield
    print(f"\ncorrupt or foreign snapshot files tried: {len(TRIED)}")


def restart_refused(tmp_path, name, data, needle=None):
    """Write ``data`` to ``name`` and restart it: must give a SessionError, leave the session
    with no problem and able to Start afterwards."""
    TRIED.append(name)
    (tmp_path / name).write_bytes(data)
    s = Session(out=io.StringIO(), err=io.StringIO(), options=Options(workdir=str(tmp_path)))
    with pytest.raises(SessionError) as e:
        s.execute(f"restart {name}")
    assert s.sim is None and s.commands_done == 0
    assert name in e.value.message, e.value.message
    if needle:
        assert needle in e.value.message, e.value.message
    # the session is as it was: Restart is still allowed first, and so is Start
    s.execute("start 40 40 40 27 12 0")
    assert s.sim is not None
    return e.value.message


def test_good_file_restarts(tmp_path, good):
    (tmp_path / "ok.sav").write_bytes(good)
    s = Session(out=io.StringIO(), err=io.StringIO(), options=Options(workdir=str(tmp_path)))
    s.execute("restart ok.sav")
    assert s.sim.scene.spheres.count == 30


@pytest.mark.parametrize("keep", [0, 1, 2, 10, 100, 0.25, 0.5, 0.9, 0.99, -1])
def test_truncated(tmp_path, good, keep):
    n = keep if isinstance(keep, int) and keep >= 0 else (
        len(good) - 1 if keep == -1 else int(len(good) * keep))
    restart_refused(tmp_path, f"cut{n}.sav", good[:n])


def _offsets(good):
    n = len(good)
    return sorted({0, 1, 2, 3, 7, 30, 64, 200, n // 7, n // 5, n // 3, n // 2, 2 * n // 3,
                   3 * n // 4, n - 200, n - 100, n - 40, n - 22, n - 10, n - 1})


def test_bit_flips_at_many_offsets(tmp_path, good):
    messages = []
    refused = []
    for off in _offsets(good):
        for mask in (0x01, 0x80, 0xFF):
            data = bytearray(good)
            data[off] ^= mask
            name = f"flip{off}-{mask}.sav"
            # a flip in a zip header field that nothing reads (e.g. a timestamp) may leave
            # the content intact: then the file must still load, and load exactly
            TRIED.append(name)
            (tmp_path / name).write_bytes(bytes(data))
            try:
                sim, _ = Simulation.from_snapshot(str(tmp_path / name))
            except SnapshotError as e:
                messages.append(str(e))
                refused.append((off, mask))
                continue
            (tmp_path / "ref.sav").write_bytes(good)
            ref_sim, _ = Simulation.from_snapshot(str(tmp_path / "ref.sav"))
            assert np.array_equal(sim.scene.spheres.position, ref_sim.scene.spheres.position)
            assert np.array_equal(sim.scene.contacts.normal_force,
                                  ref_sim.scene.contacts.normal_force)
    assert len(messages) >= 0.7 * 3 * len(_offsets(good))
    # and through the session, a few of them
    for off, mask in refused[::5]:
        data = bytearray(good)
        data[off] ^= mask
        restart_refused(tmp_path, f"sflip{off}-{mask}.sav", bytes(data))


def _rewrite(good, tmp_path, change):
    """Load the arrays of the good file, change them, write a new .npz (checksum recomputed
    unless the change touches it)."""
    (tmp_path / "src.sav").write_bytes(good)
    with np.load(tmp_path / "src.sav", allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    change(arrays)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def _meta_change(fn):
    import json

    def change(arrays):
        meta = json.loads(arrays["meta"].tobytes())
        fn(meta)
        arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
        arrays.pop("checksum")
        arrays["checksum"] = snapshot._checksum(arrays)
    return change


def test_wrong_version(tmp_path, good):
    data = _rewrite(good, tmp_path, _meta_change(lambda m: m.update(version=99)))
    restart_refused(tmp_path, "v99.sav", data, "version 99")
    data = _rewrite(good, tmp_path, _meta_change(lambda m: m.update(version="1")))
    restart_refused(tmp_path, "vstr.sav", data, "version")


@pytest.mark.parametrize("version", ["1", 1.0, [1], True, None, {"v": 1}])
def test_version_of_the_wrong_type_is_called_malformed(tmp_path, good, version):
    data = _rewrite(good, tmp_path, _meta_change(lambda m: m.update(version=version)))
    (tmp_path / "vbad.sav").write_bytes(data)
    s = Session(out=io.StringIO(), err=io.StringIO(), options=Options(workdir=str(tmp_path)))
    with pytest.raises(SessionError) as e:
        s.execute("restart vbad.sav")
    assert "version field is malformed" in e.value.message, e.value.message
    assert "reads version" not in e.value.message
    assert "file name" not in e.value.suggestion, e.value.suggestion


def test_other_format_name(tmp_path, good):
    data = _rewrite(good, tmp_path, _meta_change(lambda m: m.update(format="pfc3d")))
    restart_refused(tmp_path, "pfc.sav", data, "not a trubal snapshot")


def test_checksum_mismatch_after_array_change(tmp_path, good):
    def change(a):
        a["spheres.position"] = a["spheres.position"] + 1e-12
    restart_refused(tmp_path, "edited.sav", _rewrite(good, tmp_path, change), "checksum")


def test_missing_array_with_valid_checksum(tmp_path, good):
    def change(a):
        a.pop("spheres.velocity")
        a.pop("checksum")
        a["checksum"] = snapshot._checksum(a)
    restart_refused(tmp_path, "lacks.sav", _rewrite(good, tmp_path, change), "lacks")


def test_inconsistent_lengths_with_valid_checksum(tmp_path, good):
    def change(a):
        a["spheres.radius"] = a["spheres.radius"][:-1]
        a.pop("checksum")
        a["checksum"] = snapshot._checksum(a)
    restart_refused(tmp_path, "short.sav", _rewrite(good, tmp_path, change))


def test_meta_not_json_or_not_object(tmp_path, good):
    def bad_json(a):
        a["meta"] = np.frombuffer(b"\xff\xfe{not json", np.uint8)
    restart_refused(tmp_path, "badmeta.sav", _rewrite(good, tmp_path, bad_json), "metadata")

    def a_list(a):
        a["meta"] = np.frombuffer(b"[1, 2, 3]", np.uint8)
    restart_refused(tmp_path, "listmeta.sav", _rewrite(good, tmp_path, a_list))

    def meta_2d(a):
        a["meta"] = np.zeros((2, 2), np.float64)
    restart_refused(tmp_path, "floatmeta.sav", _rewrite(good, tmp_path, meta_2d))


def test_damaged_rng_state(tmp_path, good):
    data = _rewrite(good, tmp_path, _meta_change(
        lambda m: m["extra"].update(rng={"bit_generator": "nonsense"})))
    restart_refused(tmp_path, "rng.sav", data, "random-number state")


@pytest.mark.parametrize("name,data", [
    ("text.sav", b"start 40 40 40 27 12 0\nrad 4 1\n"),
    ("empty.sav", b""),
    ("pk.sav", b"PK"),
    ("pk-junk.sav", b"PK\x03\x04" + bytes(range(256)) * 4),
    ("utf16.sav", "héllo".encode("utf-16")),
    ("npy.sav", b"\x93NUMPY\x01\x00v\x00{'descr': '<f8', 'fortran_order': False, "
                b"'shape': (1,), }" + b" " * 60 + b"\n" + b"\0" * 8),
])
def test_not_a_snapshot(tmp_path, name, data):
    restart_refused(tmp_path, name, data)


def test_random_zip(tmp_path):
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        z.writestr("readme.txt", "hello")
        z.writestr("data.bin", os.urandom(1000))
    restart_refused(tmp_path, "random.zip", buf.getvalue())


def test_real_npz_without_meta(tmp_path):
    buf = io.BytesIO()
    np.savez(buf, a=np.arange(10), b=np.eye(3))
    restart_refused(tmp_path, "plain.npz", buf.getvalue(), "not a trubal snapshot")


def test_a_folder_and_a_missing_file(tmp_path):
    (tmp_path / "adir.sav").mkdir()
    s = Session(out=io.StringIO(), err=io.StringIO(), options=Options(workdir=str(tmp_path)))
    for name in ("adir.sav", "missing.sav", "a\x00b.sav"):
        TRIED.append(name)
        with pytest.raises(SessionError):
            s.execute(f"restart {name}")
        assert s.sim is None


class _Payload:
    """Unpickling this creates the marker file (via os.system-free open/write)."""

    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        code = f"open({self.marker!r}, 'w').write('pwned')"
        return (eval, (code,))


@pytest.mark.parametrize("where", ["meta", "checksum", "spheres.position", "extra.x"])
def test_pickle_payload_is_never_executed(tmp_path, good, where):
    marker = tmp_path / f"PWNED-{where}"
    payload = np.empty(1, dtype=object)
    payload[0] = _Payload(str(marker))

    def change(a):
        a[where] = payload
    # np.savez pickles object arrays (allow_pickle=True on write)
    data = _rewrite(good, tmp_path, change)
    # prove the payload is live: loading it WITH pickle enabled would create the marker
    probe = tmp_path / "probe.npz"
    probe.write_bytes(data)
    with np.load(probe, allow_pickle=True) as z:
        z[where]
    assert marker.exists()
    marker.unlink()
    restart_refused(tmp_path, f"pickle-{where}.sav", data)
    assert not marker.exists(), "the pickle payload was executed"


def test_raw_pickle_file_is_never_executed(tmp_path):
    marker = tmp_path / "PWNED-raw"
    data = pickle.dumps(_Payload(str(marker)))
    restart_refused(tmp_path, "raw.pkl", data)
    assert not marker.exists()
    # and a zip whose member is a pickle named like an array
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        z.writestr("meta.npy", data)
        z.writestr("checksum.npy", data)
    restart_refused(tmp_path, "pklzip.sav", buf.getvalue())
    assert not marker.exists()


# ---- atomic save ----------------------------------------------------------------------

def _leftovers(folder):
    """Temporary files of saves (hidden names, whatever the naming rule)."""
    return [p for p in os.listdir(folder) if p.startswith(".")]


def test_failure_during_save_keeps_the_old_file(tmp_path, good, monkeypatch):
    target = tmp_path / "keep.sav"
    target.write_bytes(good)
    sim, _ = Simulation.from_snapshot(str(target))
    sim.scene.spheres.position += 1.0      # a different state to save over it
    real = np.savez

    def half_then_fail(fh, **arrays):
        real(fh, **dict(list(arrays.items())[:3]))   # some bytes reach the temporary file
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savez", half_then_fail)
    s = Session(out=io.StringIO(), err=io.StringIO(), options=Options(workdir=str(tmp_path)))
    s.sim = sim
    with pytest.raises(SessionError, match="No space left"):
        s.execute("save keep.sav")
    monkeypatch.setattr(np, "savez", real)
    assert target.read_bytes() == good
    assert _leftovers(tmp_path) == []
    # an interrupt (KeyboardInterrupt) in the middle is also cleaned up
    monkeypatch.setattr(np, "savez", lambda fh, **a: (_ for _ in ()).throw(KeyboardInterrupt))
    with pytest.raises(KeyboardInterrupt):
        sim.save(str(target))
    assert target.read_bytes() == good
    assert _leftovers(tmp_path) == []


def test_kill_9_during_save_keeps_the_old_file(tmp_path):
    """A child saves a large state over an existing snapshot again and again; SIGKILL it
    mid-save: the old file still loads (old or new content, never a mix)."""
    script = textwrap.dedent("""
        import sys, numpy as np
        from trubal.engine.simulation import Simulation
        sim = Simulation([2000.0, 2000.0, 2000.0], 400000, 0)
        sim.set_radius(1.0, 1); sim.set_density(1000.0, 1)
        sim.generate(300000, 1, 1)
        sim.save(sys.argv[1])
        print("saved", flush=True)
        while True:
            sim.scene.spheres.velocity += 1.0
            sim.save(sys.argv[1])
    """)
    target = tmp_path / "big.sav"
    p = subprocess.Popen([sys.executable, "-c", script, str(target)], stdout=subprocess.PIPE,
                         text=True)
    try:
        assert p.stdout.readline().strip() == "saved"
        import time
        time.sleep(1.3)   # inside one of the later saves (each takes a fraction of a second)
        p.kill()
        p.wait(10)
    finally:
        if p.poll() is None:
            p.kill()
    sim, _ = Simulation.from_snapshot(str(target))
    assert sim.scene.spheres.count == 300000
    v = sim.scene.spheres.velocity
    assert np.all(v == v[0, 0])   # one whole save, not a mixture
    TRIED.append("kill -9")


# ---- a right checksum over impossible contents (issue 19, item 3) -------------------------

def _set(name, index, value):
    def change(a):
        a[name] = a[name].copy()
        a[name][index] = value
    return change


def _replace(name, fn):
    def change(a):
        a[name] = fn(a[name])
    return change


def _meta(fn):
    import json

    def change(a):
        meta = json.loads(a["meta"].tobytes())
        fn(meta)
        a["meta"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    return change


# name -> (change, fragment the message must hold)
IMPOSSIBLE = {
    "pair-beyond-count": (_set("contacts.second", 0, 10**6), "pair 0 joins spheres"),
    "pair-negative": (_set("contacts.second", 0, -3), "pair 0 joins spheres"),
    "pair-first-wrong": (_set("contacts.first", 0, 29), "contacts.first does not match"),
    "start-decreasing": (_set("contacts.start", 1, 10**6), "contacts.start is not a row index"),
    "radius-negative": (_set("spheres.radius", 3, -1.0), "spheres.radius[3] is -1.0"),
    "radius-zero": (_set("spheres.radius", 3, 0.0), "spheres.radius[3] is 0.0"),
    "radius-nan": (_set("spheres.radius", 2, np.nan), "spheres.radius[2] is nan"),
    "radius-inf": (_set("spheres.radius", 2, np.inf), "spheres.radius[2] is inf"),
    "position-nan": (_set("spheres.position", (4, 1), np.nan), "spheres.position[4, 1]"),
    "position-outside": (_set("spheres.position", (4, 0), -1e6), "a centre lies inside the cell"),
    "velocity-inf": (_set("spheres.velocity", (0, 2), np.inf), "spheres.velocity[0, 2] is inf"),
    "mass-nan": (_set("spheres.mass", 5, np.nan), "spheres.mass[5] is nan"),
    "mass-negative": (_set("spheres.mass", 5, -2.0), "spheres.mass[5] is -2.0"),
    "inertia-inf": (_set("spheres.inertia", 5, np.inf), "spheres.inertia[5] is inf"),
    "shear-force-nan": (_set("contacts.shear_force", (0, 0), np.nan), "contacts.shear_force"),
    "velocity-short": (_replace("spheres.velocity", lambda v: v[:-1]), "spheres.velocity has "
                       "shape (29, 3)"),
    "fixity-wide": (_replace("spheres.fixity", lambda v: np.zeros((v.shape[0], 7), v.dtype)),
                    "spheres.fixity has shape"),
    "normal-force-long": (_replace("contacts.normal_force", lambda v: np.append(v, 1.0)),
                          "contacts.normal_force has shape"),
    "cell-zero": (_set("cell.lengths", 1, 0.0), "cell.lengths[1] is 0.0"),
    "cell-negative": (_set("cell.lengths", 0, -30.0), "cell.lengths[0] is -30.0"),
    "cell-nan": (_set("cell.lengths", 2, np.nan), "cell.lengths[2] is nan"),
    "surface-type-9": (_set("spheres.surface_type", 0, 9), "spheres.surface_type[0] is 9"),
    "surface-type-negative": (_set("spheres.surface_type", 0, -1),
                              "spheres.surface_type[0] is -1"),
    "size-type-0": (_set("spheres.size_type", 1, 0), "spheres.size_type[1] is 0"),
    "fixity-7": (_set("spheres.fixity", (0, 0), 7), "spheres.fixity[0, 0] is 7"),
    "ident-repeated": (_set("spheres.ident", 0, 1), "spheres.ident is not a numbering"),
    "stiffness-nan": (_set("materials.normal_stiffness", (1, 1), np.nan),
                      "materials.normal_stiffness[1, 1] is nan"),
    "position-complex": (_replace("spheres.position", lambda v: v.astype(complex)),
                         "holds complex128 values"),
    "radius-text": (_replace("spheres.radius", lambda v: v.astype(str)), "spheres.radius holds"),
    "more-than-nball": (_meta(lambda m: m.update(max_spheres=3)), "more than its limit of 3"),
    "fraction-zero": (_meta(lambda m: m.update(time_step_fraction=0)), "time_step_fraction"),
    "fraction-text": (_meta(lambda m: m.update(time_step_fraction="0.1")), "time_step_fraction"),
    "cycle-negative": (_meta(lambda m: m.update(cycle=-4)), "cycle is -4"),
    "servo-mode-7": (_meta(lambda m: m["servo"].update(mode=7)), "mode is 7"),
    "grid-huge": (_meta(lambda m: m["lubrication"].update(grid=10**9)), "grid is 1000000000"),
    "valid-but-short-list": (_replace("contacts.start", lambda v: v[:-5] * 0),
                             "contacts.start is for 25 spheres"),
    "window-text": (_meta(lambda m: m["extra"].update(window="everywhere")), "Window"),
    "planar-text": (_meta(lambda m: m["extra"].update(planar="yes")), "2-D flag"),
}

CHILD = textwrap.dedent("""
    import io, json, sys
    from trubal.session import Options, Session, SessionError
    folder = sys.argv[1]
    for name in sys.argv[2:]:
        print(json.dumps({"started": name}), flush=True)
        s = Session(out=io.StringIO(), err=io.StringIO(), options=Options(workdir=folder))
        row = {"name": name}
        try:
            s.execute(f"restart {name}.sav")
            s.execute("c 20")
            s.execute("pr i c")
            row["outcome"] = "ran"
        except SessionError as e:
            row.update(outcome="refused", message=e.message, suggestion=e.suggestion,
                       problem=s.sim is not None)
        except Exception as e:
            row.update(outcome="raised", message=f"{type(e).__name__}: {e}")
        print(json.dumps(row), flush=True)
""")


@pytest.fixture(scope="module")
def impossible(tmp_path_factory, good):
    """Every corruption of IMPOSSIBLE written with a right checksum (by the module's own
    writer) and restarted in one child process, which a crash kills alone."""
    import json
    folder = tmp_path_factory.mktemp("impossible")
    (folder / "src.sav").write_bytes(good)
    for name, (change, _) in IMPOSSIBLE.items():
        with np.load(folder / "src.sav", allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        change(arrays)
        snapshot.write_arrays(str(folder / f"{name}.sav"), arrays)
    return run_in_children(CHILD, folder, IMPOSSIBLE, lambda name, status, stderr: {
        "name": name, "outcome": f"crashed (status {status}): {stderr[-2000:]}"})


def test_the_writer_makes_files_that_pass_their_checksum(tmp_path, good):
    (tmp_path / "src.sav").write_bytes(good)
    with np.load(tmp_path / "src.sav", allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    snapshot.write_arrays(str(tmp_path / "same.sav"), arrays)
    sim, _ = Simulation.from_snapshot(str(tmp_path / "same.sav"))
    assert sim.scene.spheres.count == 30


@pytest.mark.parametrize("name", list(IMPOSSIBLE))
def test_impossible_contents_are_refused_on_restart(impossible, name):
    row = impossible[name]
    TRIED.append(name)
    assert row["outcome"] == "refused", row
    assert f"{name}.sav" in row["message"] and not row["problem"]
    assert IMPOSSIBLE[name][1] in row["message"], row["message"]
    assert "file name" not in row["suggestion"]


def test_impossible_snapshot_through_trubal_run_exits_2(tmp_path, good):
    (tmp_path / "src.sav").write_bytes(good)
    with np.load(tmp_path / "src.sav", allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    IMPOSSIBLE["pair-beyond-count"][0](arrays)
    snapshot.write_arrays(str(tmp_path / "bad.sav"), arrays)
    (tmp_path / "go.dat").write_text("restart bad.sav\nc 20\n")
    p = subprocess.run([sys.executable, "-m", "trubal.cli", "run", "--quiet", "go.dat"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert p.returncode == 2, p.stderr
    assert "go.dat:1: error: ./bad.sav holds an impossible state: pair 0 joins" in p.stderr
    assert "Traceback" not in p.stderr


# ---- file mode and temporary files (issue 19, item 9) ---------------------------------------

def _saved_mode(tmp_path, name, umask):
    sim = random_assembly(n=6, width=30.0, cycles=0)
    old = os.umask(umask)
    try:
        sim.save(str(tmp_path / name))
    finally:
        os.umask(old)
    return os.stat(tmp_path / name).st_mode & 0o777


def test_a_new_snapshot_gets_the_mode_of_an_ordinary_file(tmp_path):
    assert _saved_mode(tmp_path, "a.sav", 0o022) == 0o644
    assert _saved_mode(tmp_path, "b.sav", 0o002) == 0o664
    assert _saved_mode(tmp_path, "c.sav", 0o077) == 0o600
    # a snapshot saved over keeps the mode it had, as a file written in place would
    os.chmod(tmp_path / "a.sav", 0o640)
    assert _saved_mode(tmp_path, "a.sav", 0o022) == 0o640
    assert _leftovers(tmp_path) == []


KILLED_MID_SAVE = textwrap.dedent("""
    import os, signal, sys
    import numpy as np
    from trubal.engine.simulation import Simulation
    sim = Simulation([30.0, 30.0, 30.0], 10, 0)
    sim.set_radius(2.0, 1)
    sim.generate(5, 1, 1)
    real = np.savez

    def half_then_killed(fh, **arrays):
        real(fh, **dict(list(arrays.items())[:3]))
        fh.flush()
        os.kill(os.getpid(), signal.SIGKILL)

    np.savez = half_then_killed
    sim.save(sys.argv[1])
""")


@pytest.mark.parametrize("then", ["save", "restart"])
def test_a_save_killed_midway_leaves_no_temporary_file_after_the_next(tmp_path, good, then):
    target = tmp_path / "run.sav"
    target.write_bytes(good)
    p = subprocess.run([sys.executable, "-c", KILLED_MID_SAVE, str(target)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == -9, p.stderr
    left = _leftovers(tmp_path)
    assert len(left) == 1, left              # the killed save's temporary file
    assert target.read_bytes() == good       # and the old file intact
    s = Session(out=io.StringIO(), err=io.StringIO(), options=Options(workdir=str(tmp_path)))
    s.execute("restart run.sav")
    if then == "save":
        s.execute("save run.sav")
    assert _leftovers(tmp_path) == []


def test_a_live_writers_temporary_file_is_left_alone(tmp_path, good):
    """Only the files of processes that no longer run are removed: a save going on in
    another process (here: this test's parent, alive) keeps its file."""
    target = tmp_path / "run.sav"
    target.write_bytes(good)
    p = subprocess.run([sys.executable, "-c", KILLED_MID_SAVE, str(target)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == -9
    (left,) = _leftovers(tmp_path)
    alive = left[:left.rindex("-") + 1] + str(os.getppid())
    os.rename(tmp_path / left, tmp_path / alive)
    Simulation.from_snapshot(str(target))[0].save(str(target))
    assert _leftovers(tmp_path) == [alive]
