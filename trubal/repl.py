"""The interactive session: `trubal` with no arguments.

On a terminal it is a prompt-toolkit session:

- history kept across sessions in ``~/.trubal_history`` (or ``$TRUBAL_HISTORY``), every line
  typed, good or bad; Up/Down walk it, Ctrl-R searches it;
- Tab completes command words and each command's keywords, items and choices, knowing the
  abbreviations (``pr `` then Tab offers PRint's items) and the state (before a problem exists
  only the commands that can come first are offered); file arguments complete as paths;
- the line is coloured as it is typed (command word, keywords, numbers, comments; a first
  word that is no command shows in red);
- a bad line prints its message on stderr and the session goes on;
- Ctrl-C during a long Cycle (or a CALL) stops it at a step boundary (every 50 cycles) and
  leaves a consistent state; Ctrl-C at the prompt clears the line;
- Ctrl-D or Stop leaves, asking first when the problem has changed since it was last saved.

When standard input is not a terminal (a pipe, a file) the lines are read plainly, with no
prompt, so scripts and tests can drive it; errors still go to stderr, and the exit status is
2 if any line failed.
"""
from __future__ import annotations

import os
import re
import signal
import sys

from .language.commands import BY_NAME, NAMES, SPECS, parse_line
from .language.syntax import InputError, matches, resolve, tokenize
from .lines import Interrupt, LineLoop
from .session import Options, Session, StopSession

PROMPT = "trubal> "
# what may come before a problem exists
FIRST = ("Start", "Restart", "HELP", "Log", "Stop", "CALL")
# commands whose argument is a file name
FILE_ARGS = ("Restart", "SAve", "CALL", "VTK")


def history_path() -> str:
    return os.environ.get("TRUBAL_HISTORY") or os.path.join(os.path.expanduser("~"),
                                                            ".trubal_history")


# ----- what the state allows ------------------------------------------------------------

def allowed_commands(session: Session) -> list[str]:
    """Command names worth offering now."""
    if session.sim is None and session.commands_done <= 0:
        return list(FIRST)
    if session.sim is None:
        return [n for n in FIRST if n != "Restart"]
    return [s.name for s in SPECS if s.available and s.name not in ("Start", "Restart")]


def words_after(spec, previous: list[str]) -> list[str]:
    """The words that may follow in a line of ``spec`` whose earlier arguments are
    ``previous`` (the words after the command word)."""
    if spec.choice:
        return list(spec.choice) if not previous else []
    if spec.items:
        out = list(spec.items)
        if previous:
            try:
                last = resolve(previous[-1], spec.items, "item")
                out += list(spec.item_flags.get(last, ()))
            except InputError:
                pass
        return out
    out = list(spec.keywords) + list(spec.flags)
    if spec.alternative is not None and not previous:
        out.append(spec.alternative.lead)
    if previous:       # no keyword right after a keyword (its value comes there)
        for k in spec.keywords:
            if matches(previous[-1], k) and not _is_number(previous[-1]):
                return []
    return out


def _is_number(text):
    try:
        float(text.replace("d", "e").replace("D", "e"))
        return True
    except ValueError:
        return False


def _resolve_command(word):
    try:
        return resolve(word, NAMES, "command")
    except InputError:
        return None


# ----- prompt-toolkit pieces -------------------------------------------------------------

def make_completer(session: Session):
    from prompt_toolkit.completion import Completer, Completion, PathCompleter
    from prompt_toolkit.document import Document

    paths = PathCompleter(expanduser=True)

    class TrubalCompleter(Completer):
        def get_completions(self, document, complete_event):
            text = document.text_before_cursor
            code = text.split(";", 1)[0]
            if len(code) < len(text):
                return                      # inside a comment
            words = [t.text for t in tokenize(code)]
            current = "" if (not code or code[-1] in " \t,=") else words.pop()
            if not words:
                for name in allowed_commands(session):
                    if name.upper().startswith(current.upper()):
                        yield Completion(name.lower(), -len(current), display=name,
                                         display_meta=BY_NAME[name].usage)
                return
            name = _resolve_command(words[0])
            if name is None:
                return
            spec = BY_NAME[name]
            if name == "HELP":
                if len(words) == 1:
                    for n in NAMES:
                        if n.upper().startswith(current.upper()):
                            yield Completion(n.lower(), -len(current), display=n)
                return
            if name in FILE_ARGS and len(words) == 1:
                yield from paths.get_completions(Document(current, len(current)),
                                                 complete_event)
                return
            for w in words_after(spec, words[1:]):
                if w.upper().startswith(current.upper()):
                    yield Completion(w.lower(), -len(current), display=w)

    return TrubalCompleter()


def make_lexer():
    from prompt_toolkit.lexers import Lexer

    class TrubalLexer(Lexer):
        def lex_document(self, document):
            lines = document.lines

            def get_line(i):
                return highlight(lines[i])
            return get_line

    return TrubalLexer()


def highlight(line: str) -> list[tuple[str, str]]:
    """(style, text) fragments of one line: the colouring of the prompt."""
    code, comment = (line.split(";", 1) + [None])[:2]
    out, pos, spec = [], 0, None
    for k, m in enumerate(re.finditer(r"[^\s,=]+", code)):
        if m.start() > pos:
            out.append(("", code[pos:m.start()]))
        word = m.group(0)
        if k == 0:
            name = _resolve_command(word)
            spec = BY_NAME.get(name) if name else None
            style = "class:command" if spec else "class:error"
        elif _is_number(word):
            style = "class:number"
        elif spec is not None and any(matches(word, w) for w in
                                      list(spec.keywords) + list(spec.flags) + list(spec.items)
                                      + list(spec.choice) + [f for fl in spec.item_flags.values()
                                                             for f in fl]
                                      + ([spec.alternative.lead] if spec.alternative else [])):
            style = "class:keyword"
        else:
            style = "class:text"
        out.append((style, word))
        pos = m.end()
    if pos < len(code):
        out.append(("", code[pos:]))
    if comment is not None:
        out.append(("class:comment", ";" + comment))
    return out


STYLE = {"command": "bold ansiblue", "keyword": "ansimagenta", "number": "ansigreen",
         "comment": "italic ansibrightblack", "error": "ansired underline", "text": ""}


# ----- running lines ---------------------------------------------------------------------

class PromptLoop(LineLoop):
    """The REPL's lines: every error is printed on stderr and the session goes on (``failed``
    says whether one did).  SIGINT sets the interrupt while a Cycle, CALL or PRObe runs, which
    stop at a step boundary; during any other command it interrupts at once.  Stop raises
    StopSession to the caller, which decides whether to leave."""

    LONG_RUNNING = ("Cycle", "CALL", "PRObe")

    def __init__(self, session: Session, stop: Interrupt):
        super().__init__(session)
        self.stop = stop
        self.failed = False

    def execute(self, text):
        self.stop.flag = False
        cmd = parse_line(text)
        if cmd is None:
            return None
        signals = (signal.SIGINT,) if cmd.name in self.LONG_RUNNING else ()
        try:
            with self.stop.catching(signals):
                return self.session.execute(text)
        finally:
            sys.stdout.flush()

    def refused(self, e, where):
        self._error(e.format(where))

    def engine_error(self, e, where, text):
        self._error(f"{where}: error: {e}")

    def keyboard_interrupt(self, where):
        self._error(f"{where}: interrupted")

    def stopped(self):
        raise

    def interrupted(self, where):
        return None          # the Cycle, CALL or PRObe said so; the session goes on

    def _error(self, text):
        print(text, file=sys.stderr)
        self.failed = True


def run_line(session: Session, line: str, stop: Interrupt, where="<prompt>") -> bool:
    """Carry out one line; print any error on stderr.  False when the line failed.
    Raises StopSession for Stop."""
    loop = PromptLoop(session, stop)
    loop.line(line, where)
    return not loop.failed


def run_repl(stdin=None) -> int:
    stdin = stdin or sys.stdin
    if _isatty(stdin) and _isatty(sys.stdout):
        return _interactive()
    return _plain(stdin)


def _plain(stdin) -> int:
    from .progress import CycleProgress
    stop = Interrupt()
    session = Session(interrupt=stop, progress=CycleProgress())
    loop = PromptLoop(session, stop)
    try:
        try:
            loop.run((line.rstrip("\n") for line in stdin), "<stdin>")
        except StopSession:
            pass
        failed = loop.failed
        if session.unsaved and session.sim is not None:
            print("note: the problem had changes that were not saved (SAve writes them)",
                  file=sys.stderr)
    finally:
        session.close()
    return 2 if failed else 0


def _interactive() -> int:
    from prompt_toolkit import PromptSession
    from prompt_toolkit.history import FileHistory
    from prompt_toolkit.styles import Style

    from . import __version__
    from .progress import CycleProgress

    stop = Interrupt()
    session = Session(options=Options(interactive=True), interrupt=stop,
                      progress=CycleProgress())
    loop = PromptLoop(session, stop)
    try:
        history = FileHistory(history_path())
    except OSError:
        from prompt_toolkit.history import InMemoryHistory
        history = InMemoryHistory()
    prompt = PromptSession(history=history, completer=make_completer(session),
                           lexer=make_lexer(), style=Style.from_dict(STYLE),
                           complete_while_typing=False, enable_history_search=False)
    print(f"trubal {__version__}: TRUBAL 1.51 commands; 'help' lists them, 'help WORD' shows "
          "one; Tab completes; Ctrl-D or 'stop' leaves.")
    try:
        while True:
            try:
                line = prompt.prompt(PROMPT)
            except KeyboardInterrupt:
                continue                   # Ctrl-C at the prompt clears the line
            except EOFError:
                if _may_leave(prompt, session):
                    break
                continue
            try:
                loop.line(line, "<prompt>")
            except StopSession:
                if _may_leave(prompt, session):
                    break
    finally:
        session.close()
    return 0


def _may_leave(prompt, session) -> bool:
    if not (session.unsaved and session.sim is not None):
        return True
    from prompt_toolkit.shortcuts import confirm
    try:
        return confirm("The problem has changes that are not saved. Leave anyway?")
    except (EOFError, KeyboardInterrupt):
        return False


def _isatty(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False
