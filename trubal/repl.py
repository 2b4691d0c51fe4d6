"""Interactive session (minimal form; the full prompt-toolkit REPL is built on this)."""
from __future__ import annotations

import sys

from .engine.simulation import EngineError
from .language.syntax import InputError
from .session import Session, SessionError, StopSession


def run_repl() -> int:
    session = Session()
    while True:
        try:
            line = input("trubal> ")
        except EOFError:
            break
        except KeyboardInterrupt:
            print()
            continue
        try:
            session.execute(line)
        except (InputError, SessionError) as e:
            print(e.format("<prompt>"), file=sys.stderr)
        except EngineError as e:
            print(f"<prompt>: error: {e}", file=sys.stderr)
        except StopSession:
            break
    session.close()
    return 0
