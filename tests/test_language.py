"""The command language: abbreviations of the thesis decks, values, and messages."""
from pathlib import Path

import pytest

from trubal.language.commands import UnknownCommand, parse_line
from trubal.language.syntax import InputError

ROOT = Path(__file__).resolve().parent.parent

EXPECTED = {"start": "Start", "run": None, "rad": "RAdius", "gen": "GENerate", "sh": "SHear",
            "no": "Normal", "fric": "FRiction", "damp": "DAmping", "dens": "Density",
            "pr": "PRint", "frac": "FRAction", "grid": "GRID", "c": "Cycle", "gain": "GAIN",
            "save": "SAve", "stop": "Stop", "restart": "Restart"}


@pytest.mark.parametrize("deck", ["compaction.dat", "triaxial.dat", "triaxial-long.dat"])
def test_every_deck_word_resolves_to_the_right_command(deck):
    for line in (ROOT / "inputs" / deck).read_text().splitlines():
        word = line.split()[0].lower()
        assert word in EXPECTED, word
        if EXPECTED[word] is None:
            with pytest.raises(UnknownCommand):
                parse_line(line)
            continue
        cmd = parse_line(line)
        assert cmd.name == EXPECTED[word], line
        if cmd.name == "PRint":
            assert [i for i, _ in cmd.items] == ["Grid", "Info", "Stress"]


def test_keyword_forms_and_unicode_minus():
    a = parse_line("c 250 S1MS2=-1.0e5")
    b = parse_line("C 250 s1ms2 \u22121.0E5")
    assert a.keywords == b.keywords == {"S1MS2": -1.0e5}
    assert parse_line("grid 0 0 \u20145e-4 0 0 0").args["ed33"] == -5e-4
    assert parse_line("dens 1.0d3 1").args["d"] == 1000.0


@pytest.mark.parametrize("word,name", [("cr", "CReat"), ("creat", "CReat"), ("fra", "FRAction"),
                                       ("fr", "FRiction"), ("d", "Density"), ("da", "DAmping"),
                                       ("pro", "PRObe"), ("gra", "GRAvity"), ("2-d", "2-D")])
def test_capitals_are_the_shortest_form(word, name):
    from trubal.language.commands import NAMES
    from trubal.language.syntax import resolve
    assert resolve(word, NAMES, "command") == name


def test_ambiguous_and_unknown_words_name_candidates():
    with pytest.raises(InputError) as e:
        parse_line("s 1 2 3")
    assert "Start" in e.value.message and "Stop" in e.value.message
    with pytest.raises(UnknownCommand) as e:
        parse_line("cyclee 10")
    assert "Cycle" in e.value.suggestion


def test_bad_argument_message_has_column_word_and_expectation():
    with pytest.raises(InputError) as e:
        parse_line("rad ten 1")
    text = e.value.format("deck.dat:3")
    assert text.startswith("deck.dat:3:5: error:")
    assert "'ten'" in text and "expected" in text
    with pytest.raises(InputError) as e:
        parse_line("gen 10 1")
    assert "isurf" in e.value.message
    with pytest.raises(InputError):
        parse_line("c 10 s0")          # keyword without value
    with pytest.raises(InputError):
        parse_line("c 10.5")           # not a whole number
    with pytest.raises(InputError):
        parse_line("fric nan 1 1")


def test_a_repeated_line_is_parsed_once_and_cannot_be_changed():
    """parse_line hands every repeat of a line the same Command, read-only, so that a caller
    changing it would fail at once instead of changing what the next caller gets."""
    a = parse_line("c 17 s0=-1e5")
    b = parse_line("c 17 s0=-1e5")
    assert a is b
    with pytest.raises(TypeError):
        a.args["n"] = 3
    with pytest.raises(TypeError):
        a.keywords["S0"] = 0.0
    with pytest.raises(AttributeError):
        a.flags.add("Log")
    assert a.args["n"] == 17 and a.keywords["S0"] == -1e5 and not a.flags
    p = parse_line("pr c all b")
    assert p.items == (("Contacts", frozenset({"All"})), ("Balls", frozenset()))
