"""Deck parameters: a deck may name values given on the command line.

Write ``$NAME`` or ``${NAME}`` anywhere in a line (NAME: a letter, then letters, digits or _);
``trubal run deck.dat --set NAME=value`` puts the value in before the line is parsed.  A
parameter the deck uses but nobody gave is an error at its line; a value given but used by no
deck is an error too (a typo in --set would otherwise go unnoticed).
"""
from __future__ import annotations

import re

from .syntax import InputError, Token

_REF = re.compile(r"\$\{([A-Za-z][A-Za-z0-9_]*)\}|\$([A-Za-z][A-Za-z0-9_]*)")


def parse_assignments(items) -> dict:
    """``["P=-1e5", "VIS=1"]`` -> {"P": "-1e5", "VIS": "1"}."""
    values = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", name) or not value.strip():
            raise ValueError(f"--set expects NAME=value (got '{item}')")
        values[name] = value.strip()
    return values


def references(line: str) -> list[str]:
    return [a or b for a, b in _REF.findall(line)]


def substitute(line: str, values: dict, used: set | None = None) -> str:
    """Replace every reference; raise InputError naming a parameter that has no value."""
    def put(m):
        name = m.group(1) or m.group(2)
        if name not in values:
            raise InputError(f"the deck uses parameter ${name}, but no value was given",
                             Token(m.group(0), m.start() + 1),
                             expected=f"a value: trubal run DECK --set {name}=...",
                             suggestion=f"add --set {name}=VALUE")
        if used is not None:
            used.add(name)
        return str(values[name])
    return _REF.sub(put, line)


def check_decks(paths, values: dict):
    """Before a run: every parameter the decks use has a value and every value is used.
    Raises ValueError with the first problem found."""
    used = {}
    for path in paths:
        try:
            with open(path, encoding="utf-8", errors="replace") as fh:
                for number, line in enumerate(fh, start=1):
                    for name in references(line.split(";")[0]):
                        used.setdefault(name, f"{path}:{number}")
        except OSError:
            continue   # the run itself reports a deck it cannot read
    missing = [n for n in used if n not in values]
    if missing:
        n = missing[0]
        raise ValueError(f"{used[n]}: the deck uses parameter ${n}, but no value was given "
                         f"(add --set {n}=VALUE)")
    unused = sorted(set(values) - set(used))
    if unused:
        raise ValueError(f"--set {', '.join(unused)}: no deck uses "
                         f"{'this parameter' if len(unused) == 1 else 'these parameters'}")
