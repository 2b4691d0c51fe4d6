"""The one deck-line loop (trubal.lines) as the batch run, CALL and the REPL use it: the same
line gives each caller's message, and an interrupt ends what it should."""
import io
import os
import signal
import subprocess
import sys

import pytest

from trubal.batch import EXIT_ERROR, EXIT_OK, run_deck
from trubal.lines import Interrupt, LineLoop
from trubal.repl import PromptLoop, run_line
from trubal.session import Options, Session, SessionError, StopSession
from helpers import small_deck

TRUBAL = os.path.join(os.path.dirname(sys.executable), "trubal")
START = "start 100 100 100 27 40 0"


def batch(tmp_path, text, **kw):
    deck = tmp_path / "deck.dat"
    deck.write_text(text)
    out, err = io.StringIO(), io.StringIO()
    code = run_deck(str(deck), options=Options(workdir=str(tmp_path)), out=out, err=err, **kw)
    return code, out.getvalue(), err.getvalue()


def test_catching_turns_a_signal_into_the_flag_and_puts_the_handler_back():
    stop = Interrupt()
    before = signal.getsignal(signal.SIGINT)
    with stop.catching((signal.SIGINT, signal.SIGTERM)):
        assert signal.getsignal(signal.SIGINT) == stop.handler
        assert signal.getsignal(signal.SIGTERM) == stop.handler
        assert stop() is False
        os.kill(os.getpid(), signal.SIGINT)       # no KeyboardInterrupt: the flag is set
        assert stop() is True
    assert signal.getsignal(signal.SIGINT) is before
    with pytest.raises(KeyboardInterrupt):        # the old handler acts again
        os.kill(os.getpid(), signal.SIGINT)


def test_one_bad_line_in_each_caller(tmp_path):
    """'rad ten 1' as a deck line, a CALLed deck's line and a line typed: the file and line
    (and column) each caller names, and what happens next."""
    (tmp_path / "part.dat").write_text("rad 10 1\nrad ten 1\nrad 20 1\n")
    code, _, err = batch(tmp_path, f"{START}\nrad ten 1\nrad 20 1\n")
    assert code == EXIT_ERROR
    assert err.startswith(f"{tmp_path / 'deck.dat'}:2:5: error: 'r' must be a number "
                          f"(at 'ten')")
    code, _, err = batch(tmp_path, f"{START}\ncall part.dat\nrad 20 1\n")
    assert code == EXIT_ERROR
    assert ":2: error: part.dat:2:5: 'r' must be a number\n" in err
    # in a session: the CALL line is refused with the deck's line in its message
    s = Session(io.StringIO(), io.StringIO(), Options(workdir=str(tmp_path)))
    s.execute(START)
    with pytest.raises(SessionError, match=r"^part.dat:2:5: 'r' must be a number$"):
        s.execute("call part.dat")
    assert s.sim.scene.materials.radius[1] == 10.0      # the line before ran, the one after not


def test_an_engine_error_in_a_called_deck_is_the_call_lines(tmp_path):
    (tmp_path / "part.dat").write_text("fric -1 1 1\n")
    code, _, err = batch(tmp_path, f"{START}\ncall part.dat\n")
    assert code == EXIT_ERROR
    assert err.endswith(":2: error: friction coefficient must be finite and not negative "
                        "(got -1)\n  in: call part.dat\n  suggestion: see 'help CALL' for the "
                        "values it accepts\n")


def test_unknown_words_and_stop_in_a_called_deck(tmp_path):
    """A called deck's unknown first word is a warning (logged while Log is on, as the
    session's warnings are); its Stop ends that deck only."""
    (tmp_path / "part.dat").write_text("rad 10 1\nbogus 1\nstop\nrad 20 1\n")
    code, _, err = batch(tmp_path, f"{START} log\ncall part.dat\nrad 30 2\nstop\nrad 40 2\n")
    assert code == EXIT_OK, err
    assert "part.dat:2:1: warning: 'bogus' is not a command" in err
    assert err.rstrip().endswith("(line skipped)")
    log = (tmp_path / "TRUBAL.OUT").read_text()
    assert "part.dat:2:1: warning: 'bogus' is not a command" in log
    assert "rad 20 1" not in log and "rad 30 2" in log and "rad 40 2" not in log
    # --strict is about the batch deck's own lines: a called deck still warns
    code, _, err = batch(tmp_path, f"{START}\ncall part.dat\n", strict=True)
    assert code == EXIT_OK and "warning: 'bogus'" in err
    code, _, err = batch(tmp_path, f"{START}\nbogus 1\n", strict=True)
    assert code == EXIT_ERROR and ":2:1: error: 'bogus' is not a command" in err


class AfterPolls(Interrupt):
    """Set once the session has polled it ``n`` times (a Ctrl-C part way through a Cycle)."""

    def __init__(self, n):
        super().__init__()
        self.n = n

    def __call__(self):
        self.n -= 1
        if self.n < 0:
            self.flag = True
        return self.flag


def test_an_interrupt_ends_a_called_deck_after_the_line(tmp_path):
    (tmp_path / "part.dat").write_text("c 400\npr i\nc 10\n")
    out, err = io.StringIO(), io.StringIO()
    stop = AfterPolls(2)
    s = Session(out, err, Options(workdir=str(tmp_path)), interrupt=stop)
    for line in small_deck(compaction=50).splitlines():
        s.execute(line)
    cycle = s.sim.scene.cycle
    stop.n = 2
    s.execute("call part.dat")
    assert "part.dat:1: CALL part.dat interrupted; the lines after it are not run" in \
        err.getvalue()
    assert "--- info ---" not in out.getvalue()
    assert cycle < s.sim.scene.cycle < cycle + 400


def test_the_prompt_loop_prints_and_goes_on(tmp_path, capsys):
    """The REPL's loop: each error on stderr with its line, the session goes on, the result
    says whether a line failed; Stop is the caller's to decide."""
    stop = Interrupt()
    s = Session(io.StringIO(), io.StringIO(), Options(workdir=str(tmp_path)), interrupt=stop)
    loop = PromptLoop(s, stop)
    assert loop.run([START, "rad ten 1", "bogus", "fric -1 1 1", "; a comment", "rad 5 1"],
                    "<stdin>") is None
    err = capsys.readouterr().err
    assert "<stdin>:2:5: error: 'r' must be a number" in err
    assert "<stdin>:3:1: error: 'bogus' is not a command" in err
    assert "<stdin>:4: error: friction coefficient must be finite" in err
    assert "in: fric" not in err                        # (the batch run's context only)
    assert loop.failed and s.sim.scene.materials.radius[1] == 5.0
    assert run_line(s, "rad 6 1", stop) is True
    assert run_line(s, "rad six 1", stop) is False
    assert "<prompt>:5: error: 'r' must be a number" in capsys.readouterr().err
    with pytest.raises(StopSession):
        run_line(s, "stop", stop)
    stop.flag = True                                    # a new line starts uninterrupted
    assert run_line(s, "rad 7 1", stop) is True and stop.flag is False


def test_the_base_loop_passes_errors_on(tmp_path):
    """LineLoop alone carries lines out and lets every error through: a caller says what a
    case does by overriding it."""
    s = Session(io.StringIO(), io.StringIO(), Options(workdir=str(tmp_path)))
    loop = LineLoop(s)
    assert loop.run([START, "rad 3 1"], "x") is None
    with pytest.raises(SessionError, match="a problem already exists"):
        loop.line(START, "x:3")
    assert loop.run(["rad 4 1", "stop", "rad 5 1"], "x") is True      # Stop ends it
    assert s.sim.scene.materials.radius[1] == 4.0
    loop = LineLoop(s, parameters={"R": "8"}, used=set())
    assert loop.line("rad $R 1", "x:1") is None and loop.used == {"R"}
    assert s.sim.scene.materials.radius[1] == 8.0


def test_a_piped_session_reports_each_bad_line_and_exits_2(tmp_path):
    (tmp_path / "part.dat").write_text("bogus 1\nstop\nrad 9 1\n")
    p = subprocess.run([TRUBAL], input=f"{START}\nrad ten 1\ncall part.dat\npr g\nstop\npr g\n",
                       capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert p.returncode == 2
    assert p.stderr.count("error:") == 1 and "<stdin>:2:5: error:" in p.stderr
    assert "part.dat:1:1: warning: 'bogus' is not a command" in p.stderr
    assert p.stdout.count("--- grid ---") == 1       # Stop in the deck did not end the session
