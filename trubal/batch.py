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

from .engine.simulation import EngineError, InstabilityError
from .language.commands import UnknownCommand
from .language.parameters import substitute
from .language.syntax import InputError, shown
from .session import Options, Session, SessionError, StopSession

EXIT_OK = 0
EXIT_ERROR = 2          # a line in a deck was wrong, or a file could not be read
EXIT_UNSTABLE = 3       # the run stopped because it became numerically unstable
EXIT_INTERRUPTED = 130  # Ctrl-C or SIGTERM: an emergency snapshot was written


class _Interrupt:
    def __init__(self):
        self.flag = False

    def __call__(self):
        return self.flag

    def handler(self, signum, frame):
        self.flag = True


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
    stop = _Interrupt()
    session = Session(out, err, options, history_name=f"{name}.history.csv", interrupt=stop,
                      progress=progress)
    old = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            old[sig] = signal.signal(sig, stop.handler)
        except ValueError:   # not the main thread
            pass
    try:
        for number, line in enumerate(lines, start=1):
            where = f"{path}:{number}"
            try:
                if "$" in line:
                    line = substitute(line, parameters or {}, used)
                session.execute(line)
            except UnknownCommand as e:
                if strict:
                    print(e.format(where), file=err)
                    return EXIT_ERROR
                print(e.format(where).replace(": error:", ": warning:", 1)
                      + "\n  (line skipped)", file=err)
            except InputError as e:
                print(e.format(where), file=err)
                return EXIT_ERROR
            except InstabilityError as e:
                print(f"{where}: error: {e}", file=err)
                return EXIT_UNSTABLE
            except (SessionError,) as e:
                print(e.format(where), file=err)
                return EXIT_ERROR
            except EngineError as e:
                print(f"{where}: error: {e}{_engine_context(line)}", file=err)
                return EXIT_ERROR
            except StopSession:
                break
            if stop.flag:
                return _emergency(session, path, name, where, err)
        return EXIT_OK
    finally:
        session.close()
        for sig, h in old.items():
            signal.signal(sig, h)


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
