"""`help` and `help WORD`: the pages of commands/, one per command."""
from __future__ import annotations

import os
from pathlib import Path

from .language.commands import NAMES
from .language.syntax import InputError, resolve


def pages_dir() -> Path:
    """commands/ beside the package in a checkout; the copy inside the package otherwise."""
    here = Path(__file__).resolve().parent
    for cand in (here.parent / "commands", here / "commands"):
        if cand.is_dir():
            return cand
    return here.parent / "commands"


def page_file(name: str) -> Path:
    return pages_dir() / (name.lower().replace("-", "") + ".md")


def help_text(word: str = "") -> str:
    if not word:
        lines = ["Commands (capital letters are the shortest abbreviation; 'help WORD' for one):"]
        row = []
        for n in NAMES:
            row.append(f"{n:10s}")
            if len(row) == 6:
                lines.append("  " + " ".join(row))
                row = []
        if row:
            lines.append("  " + " ".join(row))
        return "\n".join(lines)
    try:
        name = resolve(word, NAMES, "command")
    except InputError as e:
        return e.format()
    f = page_file(name)
    if not f.exists():
        return f"{name}: no page written yet ({os.path.relpath(f)})"
    return f.read_text()
