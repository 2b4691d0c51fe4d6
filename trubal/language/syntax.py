"""The TRUBAL command language: words, numbers, abbreviations and argument checking.

This module knows nothing of the engine.  It turns one line of text into a ``Command`` (the
resolved command name plus typed arguments) or raises ``InputError`` saying where the line is
wrong, what was expected and what to try instead.

Abbreviations follow the manual: the capital letters of a name are its shortest form
(``CReat`` may be written ``cr``, ``cre`` ... ``creat``); case does not matter.  Where two
names share those capitals (``S`` of Start and Stop) the word is ambiguous and refused; a word
that begins a name but is shorter than its capitals is refused too, naming the form to write.
"""
from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass, field
from decimal import Decimal, InvalidOperation

# characters that PDFs and word processors put where a minus sign belongs
_DASHES = dict.fromkeys(map(ord, "\u2010\u2011\u2012\u2013\u2014\u2015\u2212\ufe63\uff0d"), "-")


@dataclass
class Token:
    text: str
    column: int  # 1-based


SHOWN_MAX = 40      # characters of a user's word that a message repeats
SHOWN_PATH_MAX = 300  # of a file name (a real path is rarely longer)


def shown(text: str, limit: int = SHOWN_MAX) -> str:
    """A user's word (or line) as a message repeats it: a long one cut short, its length
    said."""
    if len(text) <= limit:
        return text
    return f"{text[:limit]}... ({len(text)} characters)"


def shown_path(path: str) -> str:
    """A file name as a message repeats it: whole unless absurdly long."""
    return shown(path, SHOWN_PATH_MAX)


class InputError(Exception):
    """A line the language cannot accept."""

    def __init__(self, message, token: Token | None = None, expected: str = "",
                 suggestion: str = ""):
        super().__init__(message)
        self.message = message
        self.token = token
        self.expected = expected
        self.suggestion = suggestion

    def format(self, where: str = "") -> str:
        col = f":{self.token.column}" if self.token is not None else ""
        text = f"{where}{col}: error: {self.message}" if where else f"error: {self.message}"
        if self.token is not None and self.token.text:
            text += f" (at '{shown(self.token.text)}')"
        if self.expected:
            text += f"\n  expected: {self.expected}"
        if self.suggestion:
            text += f"\n  suggestion: {self.suggestion}"
        return text


class UnknownWord(InputError):
    """The word begins none of the names it was looked up in."""


def tokenize(line: str) -> list[Token]:
    """Split a line into words; ``key=value`` becomes two words; ';' starts a comment.
    A byte-order mark at the start (an editor's, on a file's first line) is no word."""
    if line.startswith("\ufeff"):
        line = " " + line[1:]     # (keeps the columns of the words after it)
    line = line.translate(_DASHES)
    cut = line.find(";")
    if cut >= 0:
        line = line[:cut]
    tokens = []
    for m in re.finditer(r"[^\s,=]+", line):
        tokens.append(Token(m.group(0), m.start() + 1))
    return tokens


_NUMBER = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eEdD][+-]?\d+)?$|^[+-]?(inf|nan)$", re.I)


def parse_real(tok: Token, name: str) -> float:
    text = tok.text
    if not _NUMBER.match(text):
        raise InputError(f"'{name}' must be a number", tok, expected=f"{name}: a number such as "
                         "1.0e5 or -5e-4")
    value = float(text.replace("d", "e").replace("D", "e"))
    if not math.isfinite(value):
        raise InputError(f"'{name}' must be a finite number", tok, expected=f"{name}: a finite "
                         "number")
    return value


# the largest whole number a command takes: the engine counts cycles, spheres and draws in
# 64-bit integers, so nothing larger could be honoured exactly
INT_MAX = 2 ** 63 - 1


def parse_int(tok: Token, name: str) -> int:
    """A whole number, exactly as written (``9007199254740993`` or ``1e19`` are not rounded
    through a float), within +-INT_MAX."""
    parse_real(tok, name)
    text = tok.text.replace("d", "e").replace("D", "e")
    try:
        value = Decimal(text)
    except InvalidOperation:       # pragma: no cover (parse_real has checked the form)
        value = Decimal(float(text))
    if value != value.to_integral_value():
        raise InputError(f"'{name}' must be a whole number", tok, expected=f"{name}: a whole "
                         "number")
    if abs(value) > INT_MAX:
        raise InputError(f"'{name}' is too large: whole numbers are limited to "
                         f"+-{INT_MAX} (2**63 - 1, the engine's 64-bit counters)", tok,
                         expected=f"{name}: a whole number from -{INT_MAX} to {INT_MAX}")
    return int(value)


def min_length(name: str) -> int:
    """Number of leading capitals: the shortest accepted abbreviation."""
    n = 0
    for ch in name:
        if ch.isupper() or ch.isdigit() or ch == "-":
            n += 1
        else:
            break
    return max(n, 1)


def matches(word: str, name: str) -> bool:
    w = word.upper()
    return name.upper().startswith(w) and len(w) >= min_length(name)


def _unique_prefix(name: str, names) -> str:
    """The shortest abbreviation of ``name`` that no other of ``names`` accepts."""
    for k in range(min_length(name), len(name) + 1):
        word = name[:k]
        if all(n == name or not matches(word, n) for n in names):
            return word.lower() if k == len(name) else word.lower() + "..."
    return name.lower()


def shortest_form(name: str, names) -> str:
    """The shortest leading part of ``name`` that resolve() takes to ``name`` among ``names``,
    in lower case (longer than the manual's capitals where another name shares them:
    Start/Stop)."""
    for k in range(1, len(name) + 1):
        try:
            if resolve(name[:k], names, "name") == name:
                return name[:k].lower()
        except InputError:
            pass
    return name.lower()


_RESOLVED = {}


def resolve(word: str, names, what: str, tok: Token | None = None) -> str:
    """The one name that ``word`` abbreviates, or an InputError naming the candidates."""
    key = (word.upper(), tuple(names))
    hit = _RESOLVED.get(key)
    if hit is not None:
        return hit
    name = _resolve(word, names, what, tok)
    if len(_RESOLVED) < 4096:
        _RESOLVED[key] = name
    return name


def _resolve(word: str, names, what: str, tok: Token | None = None) -> str:
    w = word.upper()
    fits = names if len(w) <= max(map(len, names), default=0) else ()   # (else none can)
    exact = [n for n in fits if n.upper() == w]
    if exact:
        return exact[0]
    found = [n for n in fits if matches(w, n)]
    if len(found) == 1:
        return found[0]
    if len(found) > 1:
        raise InputError(f"'{shown(word)}' is ambiguous: it could be {', '.join(found)}", tok,
                         expected=f"a longer abbreviation of one {what}",
                         suggestion=" or ".join(_unique_prefix(n, names) for n in found))
    begun = [n for n in fits if n.upper().startswith(w)]
    if begun:
        # a prefix shorter than the capitals: the user means one of these, so say which
        forms = ", ".join(f"{n} needs at least '{_unique_prefix(n, names).rstrip('.')}'"
                          for n in begun)
        raise InputError(f"'{shown(word)}' is too short: {forms}", tok,
                         expected=f"an abbreviation of a {what} at least as long as its "
                                  "capital letters",
                         suggestion=" or ".join(_unique_prefix(n, names) for n in begun))
    named = {n.upper(): n for n in names}
    close = [n for n in names if n.upper().startswith(w[:2])]
    # (a word over 7/3 of a name's length cannot reach the 0.6 ratio: skip the slow look)
    if fits or len(w) <= 3 * max(map(len, named), default=0):
        for c in difflib.get_close_matches(w, list(named), 3, 0.6):
            if named[c] not in close:
                close.append(named[c])
    close = close[:4]
    suggestion = ("did you mean " + " or ".join(close) + "?") if close else ""
    raise UnknownWord(f"'{shown(word)}' is not a {what}", tok, expected=f"a {what}",
                      suggestion=suggestion or f"type 'help' for the list of {what}s")


# --- argument specification -------------------------------------------------------------

@dataclass
class Param:
    name: str
    kind: str = "real"          # real | int | text
    optional: bool = False
    default: object = None


@dataclass
class Spec:
    """One command: its name (capitals = shortest form), positional parameters, keyword
    parameters that take a value, flag words, and the words of an item list (PRint)."""
    name: str
    params: list = field(default_factory=list)
    keywords: dict = field(default_factory=dict)   # KEYWORD -> Param (value follows)
    flags: tuple = ()                              # words without value
    items: tuple = ()                              # a list of item words (PRint, Plot)
    item_flags: dict = field(default_factory=dict)  # item -> words that may follow it
    choice: tuple = ()                             # first word must be one of these (Log)
    usage: str = ""
    available: bool = True
    alternative: object = None                     # a second form, chosen by its lead word
    lead: str = ""                                 # the word that selects this form


@dataclass
class Command:
    """One parsed line.  Built with plain dicts, sets and lists; parse_line hands out a
    read-only copy (mapping proxies, frozensets, tuples) that every repeat of the line shares."""
    name: str
    args: dict
    keywords: dict
    flags: set
    items: list            # [(item, {flag words})]
    tokens: list
    line: str = ""


def _take_params(spec: Spec, params, tokens, pos, args):
    for prm in params:
        if pos >= len(tokens) or _is_word_of(spec, tokens[pos].text):
            if prm.optional:
                args[prm.name] = prm.default
                continue
            tok = tokens[pos] if pos < len(tokens) else Token("", _end_col(tokens))
            raise InputError(f"{spec.name} needs '{prm.name}'", tok if tok.text else None,
                             expected=f"usage: {spec.usage}")
        tok = tokens[pos]
        if prm.kind == "real":
            args[prm.name] = parse_real(tok, prm.name)
        elif prm.kind == "int":
            args[prm.name] = parse_int(tok, prm.name)
        else:
            args[prm.name] = tok.text
        pos += 1
    return pos


def _end_col(tokens):
    return tokens[-1].column + len(tokens[-1].text) if tokens else 1


def _is_word_of(spec: Spec, text: str) -> bool:
    if _NUMBER.match(text):
        return False
    names = list(spec.keywords) + list(spec.flags)
    return any(matches(text, n) for n in names)


def parse_tokens(spec: Spec, tokens: list[Token], line: str = "") -> Command:
    """Check the arguments (tokens after the command word) against the spec."""
    if spec.alternative is not None and tokens:
        alt = spec.alternative
        if matches(tokens[0].text, alt.lead):
            cmd = parse_tokens(alt, tokens[1:], line)
            cmd.flags.add(alt.lead)
            return cmd
    args, kw, flags, items = {}, {}, set(), []
    pos = 0
    if spec.choice:
        if not tokens:
            raise InputError(f"{spec.name} needs one of {', '.join(spec.choice)}", None,
                             expected=f"usage: {spec.usage}")
        args["choice"] = resolve(tokens[0].text, spec.choice, f"{spec.name} option", tokens[0])
        pos = 1
    pos = _take_params(spec, spec.params, tokens, pos, args)
    while pos < len(tokens):
        tok = tokens[pos]
        if spec.items:
            item = resolve(tok.text, spec.items, f"{spec.name} item", tok)
            pos += 1
            extra = set()
            allowed = spec.item_flags.get(item, ())
            while pos < len(tokens) and allowed and any(matches(tokens[pos].text, f)
                                                        for f in allowed):
                extra.add(resolve(tokens[pos].text, allowed, f"{item} option", tokens[pos]))
                pos += 1
            items.append((item, extra))
            continue
        names = list(spec.keywords) + list(spec.flags)
        if not names:
            raise InputError(f"{spec.name} takes no more arguments", tok,
                             expected=f"usage: {spec.usage}",
                             suggestion="remove the extra words")
        word = resolve(tok.text, names, f"{spec.name} keyword", tok)
        pos += 1
        if word in spec.flags:
            flags.add(word)
            continue
        prm = spec.keywords[word]
        if pos >= len(tokens):
            raise InputError(f"keyword {word} needs a value", tok,
                             expected=f"{word} v  or  {word}=v")
        if word in kw:
            raise InputError(f"keyword {word} is given twice", tok)
        vt = tokens[pos]
        kw[word] = parse_real(vt, word) if prm.kind == "real" else (
            parse_int(vt, word) if prm.kind == "int" else vt.text)
        pos += 1
    if spec.items and not items and not spec.params:
        raise InputError(f"{spec.name} needs at least one item", None,
                         expected=f"one or more of {', '.join(spec.items)}")
    return Command(spec.name, args, kw, flags, items, tokens, line)
