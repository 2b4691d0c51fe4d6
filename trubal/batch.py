"""Batch runs of decks: `trubal run DECK [DECK ...]`.

Each deck is a fresh TRUBAL run in the working directory (so a deck's `restart x.sav` finds
what an earlier deck saved) and writes `<deck name>.history.csv` there.  A line whose first word
is no command is reported as a warning and skipped, as TRUBAL did (fatal with --strict).  Any
other error stops the run with the file, line, word and a suggestion.
"""
from __future__ import annotations

import os
import signal
import sys

from .engine.simulation import InstabilityError
from .language.syntax import InputError, shown
from .lines import Interrupt, LineLoop
from .session import Options, Session

EXIT_OK = 0
EXIT_ERROR = 2          # a line in a deck was wrong, or a file could not be read
EXIT_UNSTABLE = 3       # the run stopped because it became numerically unstable
EXIT_INTERRUPTED = 130  # Ctrl-C or SIGTERM: an emergency snapshot was written


def run_deck(path: str, strict=False, options: Options | None = None, out=None, err=None,
             progress=None, parameters: dict | None = None, used: set | None = None) -> int:
    """Run one deck; ``parameters`` fill its $NAME references and the names used are added
    to ``used``."""
    out = out or sys.stdout
    err = err or sys.stderr
    options = options or Options()
    name = os.path.splitext(os.path.basename(path))[0]
    try:
        with open(path, encoding="utf-8", errors="replace") as fh:
            lines = fh.read().splitlines()
    except OSError as e:
        print(f"{path}: error: cannot read the deck: {e.strerror}", file=err)
        return EXIT_ERROR
    stop = Interrupt()
    session = Session(out, err, options, history_name=f"{name}.history.csv", interrupt=stop,
                      progress=progress)
    loop = DeckLoop(session, path, strict, err, parameters or {}, used)
    with stop.catching((signal.SIGINT, signal.SIGTERM)):
        try:
            return loop.run(lines, path)
        finally:
            session.close()


class DeckLoop(LineLoop):
    """A batch deck's lines: the first error ends the run with its exit code; an interrupt
    (SIGINT, SIGTERM) writes the emergency snapshot beside the deck."""

    def __init__(self, session, path, strict, err, parameters, used):
        super().__init__(session, parameters, used)
        self.path = path
        self.strict = strict
        self.err = err

    def unknown(self, e, where):
        if self.strict:
            print(e.format(where), file=self.err)
            return EXIT_ERROR
        print(self.skipped(e, where), file=self.err)
        return self.after(None, where)

    def refused(self, e, where):
        print(e.format(where), file=self.err)
        return EXIT_ERROR

    def engine_error(self, e, where, text):
        if isinstance(e, InstabilityError):
            print(f"{where}: error: {e}", file=self.err)
            return EXIT_UNSTABLE
        print(f"{where}: error: {e}{_engine_context(text)}", file=self.err)
        return EXIT_ERROR

    def stopped(self):
        return EXIT_OK

    def interrupted(self, where):
        name = os.path.splitext(os.path.basename(self.path))[0]
        return _emergency(self.session, self.path, name, where, self.err)

    def finished(self):
        return EXIT_OK


def _engine_context(line):
    """The line an engine refusal came from, and where to read about the command."""
    from .language.commands import parse_line
    try:
        cmd = parse_line(line)
    except InputError:
        cmd = None
    text = f"\n  in: {shown(line.strip(), 120)}"
    if cmd is not None:
        text += f"\n  suggestion: see 'help {cmd.name}' for the values it accepts"
    return text


def _emergency(session, path, name, where, err):
    target = os.path.join(os.path.dirname(os.path.abspath(path)), f"{name}.interrupted.sav")
    if session.sim is not None:
        try:
            session.sim.save(target)
        except OSError as e:
            print(f"{where}: interrupted at cycle {session.sim.scene.cycle}; the state could "
                  f"not be saved: cannot write {target}: {e.strerror}", file=err)
        else:
            print(f"{where}: interrupted at cycle {session.sim.scene.cycle}; the state is "
                  f"saved in {target} (Restart it to continue)", file=err)
    else:
        print(f"{where}: interrupted before any problem existed", file=err)
    session.flush()
    return EXIT_INTERRUPTED
