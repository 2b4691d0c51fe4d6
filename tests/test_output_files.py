"""The files a run writes: a full disk or a place that cannot be written is a message that names
the file (exit 2, no traceback) and what was written before stays on disk; a second run writing
the same history, TRUBAL.OUT or VTK series is refused; --history-every must be positive."""
from __future__ import annotations

import csv
import io
import os
import subprocess

import pytest
from click.testing import CliRunner

from trubal.batch import run_deck
from trubal.cli import main
from trubal.session import Options, Session, SessionError
from helpers import small_deck

DECK = small_deck(compaction=100) + "pr s\n"


def write_deck(tmp_path, text=DECK, name="d.dat"):
    path = tmp_path / name
    path.write_text(text)
    return path


def cli(*args):
    result = CliRunner().invoke(main, [str(a) for a in args])
    assert isinstance(result.exception, (SystemExit, type(None))), result.exception
    return result.exit_code, result.output


def history_rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def no_space(path):
    os.symlink("/dev/full", path)    # every write to it fails with ENOSPC


# ----- full disk, folders that cannot be written ---------------------------------------------

def test_full_disk_for_the_history_is_a_message_and_exit_2(tmp_path):
    deck = write_deck(tmp_path)
    no_space(tmp_path / "d.history.csv")
    code, output = cli("run", "--output-dir", tmp_path, deck)
    assert code == 2, output
    assert f"error: cannot write {tmp_path}/d.history.csv: No space left on device" in output
    assert "Traceback" not in output


def test_rows_written_before_a_failure_are_on_disk(tmp_path):
    deck = write_deck(tmp_path, DECK + "log on\nc 100\n")
    no_space(tmp_path / "TRUBAL.OUT")
    code, output = cli("run", "--output-dir", tmp_path, deck)
    assert code == 2, output
    assert f"d.dat:19: error: cannot write {tmp_path}/TRUBAL.OUT: No space left on device" \
        in output, output
    assert "Traceback" not in output
    rows = history_rows(tmp_path / "d.history.csv")
    assert [(r["cycle"], r["source"]) for r in rows] == [("50", "cycle"), ("100", "cycle"),
                                                        ("100", "print")]


@pytest.fixture
def tiny_disk(tmp_path):
    """A 16 KiB tmpfs (root only; skipped where mounting is not allowed)."""
    where = tmp_path / "disk"
    where.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=16k", "tmpfs", str(where)],
                          capture_output=True)
    if done.returncode != 0:
        pytest.skip("cannot mount a tmpfs here")
    yield where
    subprocess.run(["umount", str(where)], check=True)


def test_a_disk_that_fills_during_the_run(tmp_path, tiny_disk):
    deck = write_deck(tmp_path, DECK + "c 400\n")
    code, output = cli("run", "--history-every", "1", "--output-dir", tiny_disk, deck)
    assert code == 2, output
    assert f"cannot write {tiny_disk}/d.history.csv: No space left on device" in output
    assert "Traceback" not in output
    text = (tiny_disk / "d.history.csv").read_text()
    rows = list(csv.reader(io.StringIO(text)))
    whole = [r for r in rows[1:] if len(r) == len(rows[0])]
    assert len(whole) > 10 and [int(r[0]) for r in whole] == list(range(1, len(whole) + 1))
    assert len(text) > 12 * 1024      # the disk was filled, not given up early


def test_save_to_a_full_disk(tmp_path, tiny_disk):
    deck = write_deck(tmp_path, small_deck(compaction=10) + "save full.sav\n")
    code, output = cli("run", "--output-dir", tiny_disk, deck)
    assert code == 2, output
    assert "cannot save to full.sav: No space left on device" in output
    assert "Traceback" not in output


def test_a_picture_on_a_full_disk(tmp_path, tiny_disk):
    deck = write_deck(tmp_path, small_deck(compaction=10) + "plot b png\n")
    code, output = cli("run", "--output-dir", tiny_disk, deck)
    assert code == 2, output
    assert f"cannot write {tiny_disk}/TRB-0001.png: No space left on device" in output
    assert "Traceback" not in output
    assert (tiny_disk / "TRB.PS").read_text().endswith("%%EOF\n")


def test_an_output_folder_that_cannot_be_made(tmp_path):
    (tmp_path / "file").write_text("")
    deck = write_deck(tmp_path)
    code, output = cli("run", "--output-dir", tmp_path / "file" / "out", deck)
    assert code == 2
    assert f"error: cannot create the output folder {tmp_path}/file/out: Not a directory" \
        in output
    assert "Traceback" not in output


def test_a_folder_not_writable_even_by_root(tmp_path):
    deck = write_deck(tmp_path)
    err = io.StringIO()
    code = run_deck(str(deck), options=Options(workdir="/proc"), out=io.StringIO(), err=err)
    assert code == 2
    assert "d.dat:1: error: cannot write /proc/d.history.csv: " in err.getvalue()


@pytest.mark.parametrize("line, blocked, message", [
    ("vtk snap", "snap_spheres.vtu", "snap_spheres.vtu: No space left on device"),
    ("vtk f/run every 10", "f", "f: Not a directory"),
    ("plot b d", "TRB.PS", "TRB.PS: No space left on device"),
    ("save f/x.sav", "f", "cannot save to f/x.sav: Not a directory"),
])
def test_vtk_plot_and_save_to_places_that_cannot_be_written(tmp_path, line, blocked, message):
    if blocked == "f":
        (tmp_path / "f").write_text("")
    else:
        no_space(tmp_path / blocked)
    deck = write_deck(tmp_path, small_deck(compaction=10) + line + "\n")
    code, output = cli("run", "--output-dir", tmp_path, deck)
    assert code == 2, output
    assert "error: " in output and message in output, output
    assert "Traceback" not in output


def test_a_vtk_series_on_a_disk_that_fills(tmp_path):
    deck = write_deck(tmp_path, small_deck(compaction=10) + "c 20\n")
    no_space(tmp_path / "d_000001_spheres.vtu")
    code, output = cli("run", "--vtk-every", "5", "--output-dir", tmp_path, deck)
    assert code == 2, output
    assert f"cannot write {tmp_path}/d_000001_spheres.vtu: No space left on device" in output
    assert "Traceback" not in output
    assert (tmp_path / "d_000000_spheres.vtu").stat().st_size > 0
    assert not (tmp_path / "d.pvd.lock").exists()


# ----- two runs writing the same files ------------------------------------------------------

def session(tmp_path, name="d.history.csv"):
    return Session(io.StringIO(), io.StringIO(), Options(workdir=str(tmp_path)),
                   history_name=name)


def test_a_second_run_may_not_write_the_same_history(tmp_path):
    first = session(tmp_path)
    first.execute("start 60 60 60 27 40 0")
    second = session(tmp_path)
    with pytest.raises(SessionError) as e:
        second.execute("start 60 60 60 27 40 0")
    assert e.value.message == (f"cannot write {tmp_path}/d.history.csv: another trubal run is "
                               f"writing it")
    # the first run's file is untouched and it goes on writing
    first.execute("rad 4 1")
    first.execute("creat 30 30 30 1 1")
    first.execute("pr s")
    assert len(history_rows(tmp_path / "d.history.csv")) == 1
    # and through the batch run: exit 2, the file named
    err = io.StringIO()
    deck = write_deck(tmp_path)
    assert run_deck(str(deck), options=Options(workdir=str(tmp_path)), out=io.StringIO(),
                    err=err) == 2
    assert f"d.dat:1: error: cannot write {tmp_path}/d.history.csv: another trubal run is " \
           f"writing it" in err.getvalue()
    first.close()
    third = session(tmp_path)
    third.execute("start 60 60 60 27 40 0")   # free again once the first run has ended
    third.close()


def test_a_second_run_may_not_write_the_same_log_or_vtk_series(tmp_path):
    first, second = session(tmp_path, "a.history.csv"), session(tmp_path, "b.history.csv")
    for s in (first, second):
        s.execute("start 60 60 60 27 40 0")
        s.execute("rad 4 1")
        s.execute("creat 30 30 30 1 1")
    first.execute("log on")
    with pytest.raises(SessionError, match="TRUBAL.OUT: another trubal run is writing it"):
        second.execute("log on")
    first.execute("vtk v/run every 10")
    with pytest.raises(SessionError, match="v/run.pvd: another trubal run is writing it"):
        second.execute("vtk v/run every 10")
    first.execute("vtk v/run every 10")   # the same run may begin its series again
    first.execute("vtk v/run every 0")
    second.execute("vtk v/run every 10")
    second.close()
    assert not (tmp_path / "v" / "run.pvd.lock").exists()
    first.close()


# ----- options ------------------------------------------------------------------------------

@pytest.mark.parametrize("value", ["-3", "0"])
def test_history_every_must_be_positive(tmp_path, value):
    deck = write_deck(tmp_path)
    code, output = cli("run", "--history-every", value, "--output-dir", tmp_path, deck)
    assert code == 2
    assert "Invalid value for '--history-every'" in output
    assert not (tmp_path / "d.history.csv").exists()


# ----- VTK EVERY n writes at every n-th cycle ----------------------------------------------

def test_vtk_every_7_writes_at_every_seventh_cycle_and_keeps_the_numbers(tmp_path):
    """At cycles 105, 112, 119, 126 of a `c 30` from cycle 100 (before: only at the end, the
    history's chunks being 50 cycles long); the run's bits are those of a run without it."""
    def run(vtk):
        s = Session(io.StringIO(), io.StringIO(), Options(workdir=str(tmp_path)),
                    history_name=f"{vtk}.history.csv")
        for line in small_deck(compaction=100).splitlines():
            s.execute(line)
        if vtk:
            s.execute("vtk v/s every 7")
        times = {}
        for _ in range(30):
            s.execute("c 1")
            times[s.sim.scene.cycle] = repr(s.sim.scene.time)
        return s, times
    plain, times = run("")
    plain.close()
    with_vtk = Session(io.StringIO(), io.StringIO(), Options(workdir=str(tmp_path)),
                       history_name="v.history.csv")
    for line in small_deck(compaction=100).splitlines() + ["vtk v/s every 7", "c 30"]:
        with_vtk.execute(line)
    with_vtk.close()
    pvd = (tmp_path / "v" / "s_spheres.pvd").read_text()
    written = [line.split('timestep="')[1].split('"')[0] for line in pvd.splitlines()
               if "timestep" in line]
    assert written[1:] == [times[c] for c in (105, 112, 119, 126)]
    assert (tmp_path / "v.history.csv").read_bytes() == (tmp_path / ".history.csv").read_bytes()
    a, b = plain.sim.scene.spheres, with_vtk.sim.scene.spheres
    assert a.position.tobytes() == b.position.tobytes()
    assert a.velocity.tobytes() == b.velocity.tobytes()


# ----- TRB.PS: pages after the earlier ones, a trailer, pictures never overwritten ---------

PLOT_DECK = small_deck(compaction=50) + "plot b d png\nplot b f\nplot b d svg\n"


def test_trb_ps_structure_and_a_second_run_in_the_same_folder(tmp_path):
    deck = write_deck(tmp_path, PLOT_DECK)
    assert cli("run", "--output-dir", tmp_path, deck)[0] == 0
    first_png = (tmp_path / "TRB-0001.png").read_bytes()
    (tmp_path / "TRB-0007.png").write_bytes(b"not ours")
    code, output = cli("run", "--output-dir", tmp_path, deck)
    assert code == 0, output
    assert "plot page 4 (Bound Disks) written to TRB.PS, TRB-0008.png" in output
    assert "plot page 6 (Bound Disks) written to TRB.PS, TRB-0009.svg" in output
    ps = (tmp_path / "TRB.PS").read_text()
    lines = ps.splitlines()
    assert lines[0] == "%!PS-Adobe-3.0" and ps.count("%!PS") == 1
    header = lines[:lines.index("%%EndComments")]
    assert "%%Pages: (atend)" in header and "%%BoundingBox: 0 0 612 792" in header
    assert lines[lines.index("%%EndComments") + 2] == "%%EndProlog"
    pages = [line for line in lines if line.startswith("%%Page: ")]
    assert pages == [f"%%Page: {k} {k}" for k in range(1, 7)]
    assert ps.count("showpage") == 6
    assert ps.endswith("showpage\n%%Trailer\n%%Pages: 6\n%%EOF\n")
    assert (tmp_path / "TRB-0001.png").read_bytes() == first_png
    assert (tmp_path / "TRB-0007.png").read_bytes() == b"not ours"
    assert (tmp_path / "TRB-0003.svg").exists() and (tmp_path / "TRB-0009.svg").exists()


# ----- --quiet, the summary -----------------------------------------------------------------

def test_quiet_leaves_out_notes_but_not_warnings(tmp_path):
    deck = write_deck(tmp_path, small_deck(compaction=10) + "frobnicate\n")
    code, output = cli("run", "--quiet", "--output-dir", tmp_path, deck)
    assert code == 0
    assert "note:" not in output
    assert "warning:" in output and "frobnicate" in output
    code, output = cli("run", "--output-dir", tmp_path, deck)
    assert "note: nbox 27 requested" in output


def test_summary_has_no_peak_deviator_for_a_compaction(tmp_path, capsys):
    from trubal import summary
    iso = write_deck(tmp_path, small_deck(compaction=100) + "c 100 s0=-1e4\n", "iso.dat")
    axial = write_deck(tmp_path, small_deck(compaction=100) + "grid 0 0 -1e-2 0 0 0\n"
                       "c 100 s1ms2=-1e4\n", "axial.dat")
    for deck in (iso, axial):
        assert run_deck(str(deck), options=Options(workdir=str(tmp_path)), out=io.StringIO(),
                        err=io.StringIO()) == 0
    summary.main([str(tmp_path / "iso.history.csv"), str(tmp_path / "axial.history.csv")])
    iso_text, axial_text = capsys.readouterr().out.split("== ")[1:]
    assert "peak_deviator" not in iso_text and "axial_strain" not in iso_text
    assert "no axial strain" in iso_text and "final_porosity" in iso_text
    assert "peak_deviator" in axial_text and "axial_strain_at_peak" in axial_text
    empty = tmp_path / "empty.history.csv"
    empty.write_text((tmp_path / "iso.history.csv").read_text().splitlines()[0] + "\n")
    assert summary.summarize(str(empty))["rows"] == 0


def test_plot_of_a_sphere_far_outside_the_slice_gives_no_numpy_warning(tmp_path):
    import warnings
    from trubal import trbplot
    s = session(tmp_path)
    for line in ("start 60 60 60 27 40 0", "rad 4 1", "creat 30 30 30 1 1",
                 "creat 30 30 20 1 1"):
        s.execute(line)
    s.sim.scene.cell.lengths[2] = 1e200     # a cell this tall: dz ** 2 is beyond a double
    s.sim.scene.spheres.position[1, 2] = 5e199 + 2.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        shapes = trbplot.elements(s.sim, ["Disks"])
    assert len(shapes["circle"]) == 1
    s.close()


def test_an_emergency_save_that_cannot_be_written(tmp_path):
    import signal
    import sys
    import time
    deck = write_deck(tmp_path, small_deck(compaction=10) + "c 100000000 s0=-2e5\n", "long.dat")
    (tmp_path / "long.interrupted.sav").mkdir()     # so the snapshot cannot go there
    hist = tmp_path / "long.history.csv"
    p = subprocess.Popen([sys.executable, "-m", "trubal.cli", "run", "-q", str(deck)],
                         cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        t0 = time.time()
        while time.time() - t0 < 120 and p.poll() is None:
            if hist.exists() and len(hist.read_text().splitlines()) > 3:
                break
            time.sleep(0.05)
        assert p.poll() is None, p.communicate()
        p.send_signal(signal.SIGINT)
        _out, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 130, err
    assert "the state could not be saved: cannot write " in err
    assert "long.interrupted.sav: Is a directory" in err and "Traceback" not in err


def test_a_log_on_a_full_disk_is_closed_and_the_session_goes_on(tmp_path):
    no_space(tmp_path / "TRUBAL.OUT")
    s = session(tmp_path)
    s.execute("start 60 60 60 27 40 0")
    s.execute("log on")
    with pytest.raises(SessionError) as e:
        s.execute("rad 4 1")      # its echo to the log fails: the line is not carried out
    assert e.value.message == f"cannot write {tmp_path}/TRUBAL.OUT: No space left on device"
    assert "the log is closed now" in e.value.suggestion
    assert s.log_fh is None
    s.execute("rad 4 1")          # the next lines work: nothing is left half done
    s.execute("creat 30 30 30 1 1")
    s.execute("pr s")
    s.close()
    assert len(history_rows(tmp_path / "d.history.csv")) == 1


def test_a_second_process_is_refused(tmp_path):
    import sys
    deck = write_deck(tmp_path)
    first = session(tmp_path)
    first.execute("start 60 60 60 27 40 0")        # this process writes d.history.csv
    done = subprocess.run([sys.executable, "-m", "trubal.cli", "run", str(deck)],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    first.close()
    assert done.returncode == 2, done.stderr
    assert "error: cannot write d.history.csv: another trubal run is writing it" in done.stderr
    assert "Traceback" not in done.stderr
    assert (tmp_path / "d.history.csv").read_text().startswith("cycle,time,")
