"""PRint items agree with the measurements; Log writes TRUBAL.OUT; New and Stop."""
import io

from trubal.batch import run_deck
from trubal.session import Options
from helpers import small_deck

DECK = small_deck(log=True, damping=False, servo=False) + """pr i s b c ch e m p
log off
pr g
c 10
"""


def test_print_items_and_log(tmp_path):
    p = tmp_path / "p.dat"
    p.write_text(DECK)
    out = io.StringIO()
    assert run_deck(str(p), options=Options(workdir=str(tmp_path)), out=out,
                    err=io.StringIO()) == 0
    text = out.getvalue()
    for head in ("--- info ---", "--- stress", "--- balls ---", "--- contacts (",
                 "--- contact normal-force histogram ---", "--- box entries ---",
                 "--- memory map ---", "--- stress partitions", "--- grid ---"):
        assert head in text, head
    # the number of contacts listed equals the count in Info and in the history row
    import csv
    rows = list(csv.DictReader(open(tmp_path / "p.history.csv")))
    printed = [r for r in rows if r["source"] == "print"][0]
    n = int(printed["contacts"])
    assert n > 0
    assert f"--- contacts ({n}) ---" in text
    assert f"contacts {n}   coordination {2 * n / 35:.4f}" in text
    # the partition 'all' carries the whole cell stress (the cell stress is measured at the
    # start of the last step, the partition with the branch vectors after it: a small lag)
    line = [ln for ln in text.splitlines() if ln.strip().startswith("all ")][0]
    assert abs(float(line.split()[2]) - float(printed["s11"])) <= 1e-2 * abs(float(printed["s11"]))
    log = (tmp_path / "TRUBAL.OUT").read_text()
    assert "c 900" in log and "--- info ---" in log          # echoed while Log is on
    assert "c 10" not in log.splitlines()                      # not echoed after Log OFF
    assert "--- grid ---" in log                               # but PRint output still is


def test_new_then_start_again_and_stop(tmp_path):
    p = tmp_path / "n.dat"
    p.write_text("start 60 60 60 27 40 0\nrad 4 1\nnew\nstart 30 30 30 27 10 0\npr g\n"
                 "stop\npr i\n")
    out = io.StringIO()
    assert run_deck(str(p), options=Options(workdir=str(tmp_path)), out=out,
                    err=io.StringIO()) == 0
    assert "x 30" in out.getvalue()
    assert "--- info ---" not in out.getvalue()    # nothing runs after Stop
    assert (tmp_path / "n-2.history.csv").exists()


def test_print_after_a_setting_that_asks_for_a_rebuild_still_counts_contacts(tmp_path):
    """VIScosity (and GENerate) mark the list for a rebuild; the last step's contacts are
    still there and PRint must show them, not zero."""
    p = tmp_path / "v.dat"
    p.write_text(DECK.replace("log off\npr g\nc 10\n", "") + "vis 1 method closed\npr i\n")
    out = io.StringIO()
    assert run_deck(str(p), options=Options(workdir=str(tmp_path)), out=out,
                    err=io.StringIO()) == 0
    infos = [ln for ln in out.getvalue().splitlines() if ln.lstrip().startswith("spheres ") and " contacts " in ln]
    assert len(infos) == 2 and infos[0] == infos[1] and " contacts 0 " not in infos[1]


def test_history_rows_stay_on_multiples_of_50_after_an_odd_cycle(tmp_path):
    """A history every 50 cycles means cycles 50, 100, ...: a Cycle of 32 first does not shift
    the later rows off those counts (nor drop them, as chunks 32 + 50 k would)."""
    import csv
    p = tmp_path / "h.dat"
    p.write_text(small_deck(compaction=32, damping=False) + "c 250\nc 7\nc 100\n")
    assert run_deck(str(p), options=Options(workdir=str(tmp_path)), out=io.StringIO(),
                    err=io.StringIO()) == 0
    cycles = [int(r["cycle"]) for r in csv.DictReader(open(tmp_path / "h.history.csv"))
              if r["source"] == "cycle"]
    assert cycles == list(range(50, 389, 50))
