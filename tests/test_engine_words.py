"""The engine knows no command language (issue 17, part 5; docs/architecture.md): no string in
trubal/engine/ or trubal/lubrication/ (the calculator, a front end, aside) names a command
word as the manual writes it (its capitals the shortest form: FRAction, RAdius, PRint Balls).
Its refusals carry what went wrong as data, and the interpreter (trubal/refusals.py) words
them; every code the engine may raise is worded there or shown in the engine's own words."""
import ast
import pickle
import re
from pathlib import Path

import pytest

from trubal.engine.errors import REASONS, EngineError, InstabilityError, Note, OutOfRange
from trubal.language.commands import SPECS

ROOT = Path(__file__).resolve().parent.parent / "trubal"
ENGINE_FILES = sorted(ROOT.glob("engine/*.py")) + sorted(
    p for p in ROOT.glob("lubrication/*.py") if p.name != "calculator.py")

# The engine's own names of the stress measures its servo controls (state.SERVO_NAMES), which
# Cycle's keywords are named after: a target reaches the engine under the name it has there.
ENGINE_NAMES = {"S0", "S1MS2", "S11", "S22", "S33"}


def command_words():
    """Every word a command line may hold in the manual's form: the commands, their keywords,
    flags, items, item flags, choices and the lead word of a second form."""
    words = set()
    for spec in SPECS:
        for s in (spec, spec.alternative):
            if s is None:
                continue
            words.add(s.name)
            words.update(s.keywords, s.flags, s.items, s.choice)
            for flags in s.item_flags.values():
                words.update(flags)
            if s.lead:
                words.add(s.lead)
    return words - ENGINE_NAMES


WORDS = command_words()
PATTERN = re.compile(r"(?<![\w-])(" + "|".join(
    re.escape(w) for w in sorted(WORDS, key=len, reverse=True)) + r")(?![\w-])")


def _docstrings(tree):
    docs = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                docs.add(id(body[0].value))
    return docs


def command_words_in(source, name="<source>"):
    """(line, word, text) for each command word in a string literal of ``source`` (the
    literal parts of f-strings included; docstrings and comments not)."""
    tree = ast.parse(source, name)
    docs = _docstrings(tree)
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) \
                and id(node) not in docs:
            for m in PATTERN.finditer(node.value):
                found.append((node.lineno, m.group(1), node.value))
    return sorted(found)


def test_the_scan_sees_command_words_in_strings_only():
    assert {"FRAction", "RAdius", "PRint", "Balls", "GENerate", "HMAX", "2-D", "Seed"} <= WORDS
    source = ('"""Reduce FRAction in a docstring."""\n'
              '# give RAdius r in a comment\n'
              'def f(t, frac):\n'
              '    """PRint Balls lists them."""\n'
              '    a = f"no radius for size type {t}: give RAdius r {t} first"\n'
              '    b = ("the run is blowing up. Reduce "\n'
              '         f"FRAction (now {frac:g})")\n'
              '    c = "in 2-D mode"\n'
              '    d = "a fraction, a radius, 3-D, DAmpings, GENerated"\n'
              '    return a, b, c, d\n')
    assert [(line, word) for line, word, _ in command_words_in(source)] == [
        (5, "RAdius"), (6, "FRAction"), (8, "2-D")]


@pytest.mark.parametrize("path", ENGINE_FILES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_no_command_word_in_an_engine_string(path):
    found = command_words_in(path.read_text(encoding="utf-8"), str(path))
    assert not found, (
        f"{path.relative_to(ROOT.parent)} names command words: "
        + "; ".join(f"line {line}: {word!r} in {text[:70]!r}" for line, word, text in found)
        + ". The engine raises EngineError(reason, plain text, **data); trubal/refusals.py "
          "words it")


def test_every_reason_the_engine_gives_is_worded_or_plain():
    from trubal import refusals
    assert set(REASONS) == set(refusals.WORDED) | set(refusals.PLAIN)
    assert not set(refusals.WORDED) & set(refusals.PLAIN)


def _raised_reasons():
    """The reason codes of every EngineError, InstabilityError and Note the engine builds."""
    codes = set()
    for path in ENGINE_FILES:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call) and getattr(node.func, "id", getattr(
                    node.func, "attr", None)) in ("EngineError", "InstabilityError", "Note") \
                    and node.args and isinstance(node.args[0], ast.Constant):
                codes.add((path.name, node.args[0].value))
    return codes


def test_every_reason_raised_is_documented():
    raised = _raised_reasons()
    assert len(raised) > 30
    assert {code for _, code in raised} <= set(REASONS), sorted(
        (f, c) for f, c in raised if c not in REASONS)


def test_an_error_carries_its_reason_and_data():
    e = EngineError("no_radius", "no radius is defined for size type 2", size_type=2)
    assert (e.reason, e.data, str(e)) == ("no_radius", {"size_type": 2},
                                          "no radius is defined for size type 2")
    assert not e.worded
    assert e.reword("in other words") is e and str(e) == "in other words" and e.worded
    assert e.reason == "no_radius" and e.data == {"size_type": 2}
    r = OutOfRange("box_request", -1, 0)
    assert isinstance(r, EngineError) and r.reason == "out_of_range"
    assert (r.quantity, r.value, r.low, r.high) == ("box_request", -1, 0, None)
    assert issubclass(InstabilityError, EngineError)
    for err in (e, r, InstabilityError("overlap", "an overlap", at=3, kept=0)):
        back = pickle.loads(pickle.dumps(err))     # (a sweep's worker may send one back)
        assert (type(back), back.args, back.__dict__) == (type(err), err.args, err.__dict__)
    n = Note("servo_hunting", "the servo is hunting", swings=5)
    assert (n.reason, n.data, str(n)) == ("servo_hunting", {"swings": 5}, "the servo is hunting")
