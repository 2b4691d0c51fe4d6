"""Carrying out lines of commands: the one loop of a batch deck (`trubal run`), a deck CALLed
from a session, and the REPL (piped or typed at the prompt).

``LineLoop.line`` runs a line through ``Session.execute`` (which logs it to TRUBAL.OUT while
Log is on) and sorts what can go wrong into the same cases for every caller: a first word that
is no command (``UnknownCommand``), a line the language or the session refuses (``InputError``,
``SessionError``), an engine refusal (``EngineError``, of which ``InstabilityError``: the run
became unstable), Stop, and Ctrl-C.  After a line it asks the session's interrupt whether the
run was stopped (at a step boundary, so the state is consistent).  ``LineLoop.run`` does that
for each line of a deck, naming the n-th '<source>:n' in messages.  What each case does is all
that differs between the callers; their subclasses say it:

- a batch deck (``trubal.batch``): an unknown command is warned about and skipped (an error
  with --strict); any other error ends the deck with its exit code; an interrupt writes the
  emergency snapshot;
- a CALLed deck (``CallLoop``, here): warned about and skipped; a refusal becomes the CALL
  line's SessionError naming the deck line; an engine error goes on to the line that called;
  Stop or an interrupt ends the called deck only;
- the REPL (``trubal.repl``): every error is printed and the session goes on; Ctrl-C stops a
  Cycle, CALL or PRObe at a step boundary and anything else at once.

``Interrupt`` is the flag the session polls between the chunks of a Cycle, CALL or PRObe; its
``catching`` installs it as the handler of SIGINT (and SIGTERM) while a deck or a command runs.
"""
from __future__ import annotations

import signal
from contextlib import contextmanager

from .engine.simulation import EngineError
from .language.commands import UnknownCommand
from .language.parameters import substitute
from .language.syntax import InputError
from .session import SessionError, StopSession


class Interrupt:
    """The session's interrupt: set by a signal while a deck or a long command runs."""

    def __init__(self):
        self.flag = False

    def __call__(self):
        return self.flag

    def handler(self, signum, frame):
        self.flag = True

    @contextmanager
    def catching(self, signals=(signal.SIGINT,)):
        """Within: each of ``signals`` sets the flag (instead of raising KeyboardInterrupt or
        ending the process); the handlers before are put back after.  Outside the main thread
        no handler can be installed, and none is."""
        old = {}
        for sig in signals:
            try:
                old[sig] = signal.signal(sig, self.handler)
            except ValueError:        # not the main thread
                pass
        try:
            yield self
        finally:
            for sig, h in old.items():
                signal.signal(sig, h)


class LineLoop:
    """Lines of commands carried out on ``session``.  The case methods (``unknown``,
    ``refused``, ``engine_error``, ``stopped``, ``keyboard_interrupt``, ``interrupted``,
    ``finished``) return None to go on with the next line, or a verdict that ends the loop
    (``run`` returns it); the error cases are called while the exception is handled, so a bare
    ``raise`` passes it on."""

    def __init__(self, session, parameters: dict | None = None, used: set | None = None):
        self.session = session
        self.parameters = parameters   # values for $NAME (None: lines are taken as written)
        self.used = used               # the parameter names used are added to it

    def run(self, lines, source: str):
        """Carry out ``lines`` (any iterable of strings, read as it is consumed), the n-th
        named '<source>:n'; returns the verdict that ended the loop, or ``finished()``."""
        for number, text in enumerate(lines, start=1):
            verdict = self.line(text, f"{source}:{number}")
            if verdict is not None:
                return verdict
        return self.finished()

    def line(self, text: str, where: str):
        """Carry out one line; ``where`` names it in messages.  None: go on."""
        try:
            if self.parameters is not None and "$" in text:
                text = substitute(text, self.parameters, self.used)
            result = self.execute(text)
        except UnknownCommand as e:
            return self.unknown(e, where)
        except (InputError, SessionError) as e:
            return self.refused(e, where)
        except EngineError as e:
            return self.engine_error(e, where, text)
        except StopSession:
            return self.stopped()
        except KeyboardInterrupt:
            return self.keyboard_interrupt(where)
        return self.after(result, where)

    def execute(self, text: str):
        return self.session.execute(text)

    def after(self, result, where: str):
        """After a line: if the session's interrupt has stopped the run (a Cycle's report
        says so, or the interrupt does), ``interrupted``."""
        poll = self.session.interrupt
        if getattr(result, "interrupted", False) or (poll is not None and poll()):
            return self.interrupted(where)
        return None

    @staticmethod
    def skipped(e: UnknownCommand, where: str) -> str:
        """The warning for a line whose first word is no command, skipped as TRUBAL did."""
        return e.format(where).replace(": error:", ": warning:", 1) + "\n  (line skipped)"

    # ----- the cases: by default an error passes on, Stop and the end of the lines end ------
    def unknown(self, e: UnknownCommand, where: str):
        return self.refused(e, where)

    def refused(self, e, where: str):
        raise

    def engine_error(self, e: EngineError, where: str, text: str):
        raise

    def stopped(self):
        return True

    def keyboard_interrupt(self, where: str):
        raise

    def interrupted(self, where: str):
        return True

    def finished(self):
        return None


class CallLoop(LineLoop):
    """The lines of a deck CALLed from a session, as if typed there (``Session.do_call``)."""

    def __init__(self, session, name: str):
        super().__init__(session)
        self.name = name

    def unknown(self, e, where):
        self.session.warn(self.skipped(e, where))

    def refused(self, e, where):
        token = getattr(e, "token", None)
        at = f":{token.column}" if token is not None else ""
        raise SessionError(f"{where}{at}: {e.message}", e.suggestion or
                           getattr(e, "expected", "")) from None

    def interrupted(self, where):
        self.session.warn(f"{where}: CALL {self.name} interrupted; the lines after it are not "
                          f"run")
        return True
