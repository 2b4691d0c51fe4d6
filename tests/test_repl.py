"""The interactive session: driven in a pseudo-terminal (pexpect), and through a pipe."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from trubal.language.commands import BY_NAME
from trubal.repl import allowed_commands, highlight, make_completer, words_after
from trubal.session import Session

TRUBAL = str(Path(sys.executable).with_name("trubal"))
ANSI = re.compile(r"\x1b\[[0-9;?]*[ -/]*[@-~]|\x1b[()][0-9A-B]|\x1b[=>]|\r")

SETUP = ["rad 10 1", "dens 1000 1", "no 1e8 1 1", "sh 1e8 1 1", "fric 0.5 1 1",
         "damp .5 .25 0 0"]


def completions(session, text):
    from prompt_toolkit.completion import CompleteEvent
    from prompt_toolkit.document import Document
    return [c.text for c in make_completer(session).get_completions(
        Document(text, len(text)), CompleteEvent(completion_requested=True))]


# ----- the pieces, without a terminal ----------------------------------------------------

def test_completion_knows_the_state():
    s = Session()
    assert set(completions(s, "")) == {"start", "restart", "help", "log", "stop", "call"}
    assert completions(s, "c") == ["call"]          # no Cycle before a problem
    s.execute("start 100 100 100 27 10")
    words = completions(s, "")
    assert "cycle" in words and "print" in words and "vtk" in words
    assert "start" not in words and "restart" not in words
    assert "creat" in words and "2-d" in words      # the whole command set is available


def test_completion_of_keywords_items_and_abbreviations():
    s = Session()
    s.execute("start 100 100 100 27 10")
    assert completions(s, "pr ") == [w.lower() for w in BY_NAME["PRint"].items]
    assert completions(s, "pr i") == ["info"]
    assert "all" in completions(s, "pr c ")          # Contacts' own words
    assert completions(s, "c 100 s1") == ["s1ms2", "s11"]
    assert completions(s, "c 100 s0 ") == []         # a value comes there
    assert completions(s, "l ") == ["on", "off"]
    assert completions(s, "gen ") == ["seed"]
    assert completions(s, "help fr") == ["friction", "fraction"]
    assert completions(s, "vtk out every") == ["every"]
    assert completions(s, "c 100 ; s") == []         # nothing inside a comment


def test_words_after_a_choice():
    assert words_after(BY_NAME["Log"], ["on"]) == []


def test_highlight():
    frags = highlight("c 250 S1MS2=-1e5 ; shear")
    styles = {text: style for style, text in frags}
    assert styles["c"] == "class:command"
    assert styles["250"] == "class:number"
    assert styles["S1MS2"] == "class:keyword"
    assert styles["; shear"] == "class:comment"
    assert highlight("bogus 1")[0] == ("class:error", "bogus")
    assert "".join(t for _, t in highlight("pr g,i  s ;x")) == "pr g,i  s ;x"


def test_allowed_after_new():
    s = Session()
    s.execute("start 100 100 100 27 10")
    s.execute("new")
    assert "restart" in [n.lower() for n in allowed_commands(s)]


# ----- through a pipe --------------------------------------------------------------------

def test_piped_session(tmp_path):
    deck = tmp_path / "part.dat"
    deck.write_text("gen 30 1 1\nnot-a-command here\nc 100\nstop\nc 100\n")
    lines = ["help vtk", "start 100 100 100 27 40", *SETUP, "bogus 1", f"call {deck}",
             "pr i", "vtk snap", "save x.sav", "stop", "pr i"]
    p = subprocess.run([TRUBAL], input="\n".join(lines) + "\n", capture_output=True,
                       text=True, cwd=tmp_path, timeout=120)
    assert p.returncode == 2, p.stderr                 # a line failed
    assert "Writes the spheres, the contact network" in p.stdout   # help vtk, rendered
    assert "```" not in p.stdout
    assert "generated 30 spheres" in p.stdout
    assert "cycle 100 " in p.stdout                    # Stop ended the deck, not the session
    assert "'bogus' is not a command" in p.stderr
    assert "<stdin>:" in p.stderr
    assert "not-a-command" in p.stderr and "line skipped" in p.stderr
    assert (tmp_path / "x.sav").exists()
    assert (tmp_path / "snap_spheres.vtu").exists()
    assert p.stdout.count("--- info ---") == 1        # nothing after stop


def test_piped_call_error_names_the_deck_line(tmp_path):
    deck = tmp_path / "bad.dat"
    deck.write_text("rad 10 1\nrad ten 1\nrad 20 1\n")
    p = subprocess.run([TRUBAL], input=f"start 100 100 100 27 4\ncall {deck}\npr i\n",
                       capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert "bad.dat:2:5: 'r' must be a number" in p.stderr
    assert "--- info ---" in p.stdout                  # the session went on


# ----- in a pseudo-terminal --------------------------------------------------------------

pexpect = pytest.importorskip("pexpect")


class Screen:
    """What the terminal has shown, escape codes removed; ``expect`` waits for a regex in
    the text after the previous match."""

    def __init__(self, child, timeout=60):
        self.child = child
        self.timeout = timeout
        self.raw = ""
        self.pos = 0
        self.match = None

    @property
    def text(self):
        return ANSI.sub("", self.raw)

    def expect(self, pattern):
        import time
        deadline = time.monotonic() + self.timeout
        rx = re.compile(pattern)
        while True:
            m = rx.search(self.text, self.pos)
            if m:
                self.pos = m.end()
                self.match = m
                return m
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out waiting for {pattern!r}; screen ends with:\n"
                                     f"{self.text[-1500:]}")
            try:
                self.raw += self.child.read_nonblocking(4096, timeout=0.2)
            except pexpect.TIMEOUT:
                pass
            except pexpect.EOF:
                m = rx.search(self.text, self.pos)
                if m:
                    self.match = m
                    return m
                raise AssertionError(f"the session ended waiting for {pattern!r}:\n"
                                     f"{self.text[-1500:]}") from None


def spawn(tmp_path):
    env = dict(os.environ, TRUBAL_HISTORY=str(tmp_path / "history"), TERM="xterm",
               PROMPT_TOOLKIT_NO_CPR="1", COLUMNS="120", LINES="40")
    child = pexpect.spawn(TRUBAL, cwd=str(tmp_path), env=env, encoding="utf-8",
                          dimensions=(40, 120), timeout=60)
    return child, Screen(child)


def test_interactive_session(tmp_path):
    child, scr = spawn(tmp_path)
    expect = scr.expect
    try:
        expect("Tab completes")
        expect("trubal>")
        # state-aware completion: before a problem, 'c' can only be CALL ...
        child.send("c\t")
        expect("call")
        child.send("\x03")                          # ... and Ctrl-C clears the line
        expect("trubal>")
        child.sendline("start 200 200 200 64 400")
        expect("trubal>")
        for line in SETUP:                          # abbreviations: rad, dens, no, sh ...
            child.sendline(line)
            expect("trubal>")
        child.send("gen\t")                         # Tab completes 'generate'
        expect("generate")
        child.sendline(" 400 1 1")
        expect(r"generated \d+ spheres")
        expect("trubal>")
        child.sendline("cyclee 10")                 # a bad line: message, session goes on
        expect("not a command")
        expect("trubal>")
        # (slow enough that no overlap stops the run before the Ctrl-C below: at 1e-3 the
        # sample reaches the overlap limit within a second)
        child.sendline("grid -1e-5 -1e-5 -1e-5")
        expect("trubal>")
        child.sendline("c 100")                     # compile the kernels before timing
        expect("trubal>")
        child.sendline("c 10000000")                # far too long to wait for
        expect("cycles/s")                          # the progress bar, with its rate
        child.send("\x03")                          # Ctrl-C: stop at a step boundary
        expect(r"interrupted after (\d+) of 10000000 cycles \(cycle (\d+)\)")
        stopped = int(scr.match.group(2))
        assert stopped % 50 == 0 and 100 < stopped < 10000100
        expect("trubal>")
        child.sendline("pr i")                      # a consistent state, at that cycle
        expect(r"cycle (\d+) ")
        assert int(scr.match.group(1)) == stopped
        expect("trubal>")
        child.sendline("save x.sav")
        expect(f"saved to x.sav at cycle {stopped}")
        expect("trubal>")
        child.sendline("stop")
        child.expect(pexpect.EOF)
        scr.raw += child.before
    finally:
        if child.isalive():
            child.terminate(force=True)
    text = scr.text
    assert "cycles/s" in text                      # the bar showed the rate
    assert "error:" in text
    assert "Leave anyway" not in text              # saved, so no question
    assert (tmp_path / "x.sav").exists()
    history = (tmp_path / "history").read_text()
    assert "+cyclee 10" in history and "+save x.sav" in history   # nothing typed is lost


def test_interactive_asks_before_dropping_unsaved(tmp_path):
    child, scr = spawn(tmp_path)
    expect = scr.expect
    try:
        expect("trubal>")
        child.sendline("start 100 100 100 27 10")
        expect("trubal>")
        child.sendline("stop")
        expect(r"Leave anyway\?")
        child.send("n")
        expect("trubal>")                   # still there
        child.sendline("pr i")
        expect("--- info ---")
        expect("trubal>")
        child.send("\x12pr")                       # Ctrl-R searches the history ...
        expect("reverse-i-search")
        child.send("\r")                           # Enter takes what it found,
        expect("trubal> pr i")
        child.send("\r")                           # and Enter runs it
        expect("--- info ---")
        expect("trubal>")
        child.sendeof()                            # Ctrl-D asks too
        expect(r"Leave anyway\?")
        child.send("y")
        child.expect(pexpect.EOF)
    finally:
        if child.isalive():
            child.terminate(force=True)


def test_tutorial_session_runs(tmp_path):
    """docs/tutorial.md: its ```trubal blocks, typed one after the other, run without error."""
    text = (Path(__file__).resolve().parents[1] / "docs" / "tutorial.md").read_text()
    lines = "".join(re.findall(r"```trubal\n(.*?)```", text, re.S))
    p = subprocess.run([TRUBAL], input=lines, capture_output=True, text=True, cwd=tmp_path,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    assert "error" not in p.stderr
    assert "saved to sheared.sav at cycle 25000" in p.stdout
    assert (tmp_path / "views" / "shear.pvd").exists()
