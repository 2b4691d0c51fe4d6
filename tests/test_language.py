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
# the first words of every deck under inputs/, and the command each named before issue 19
# (None: no command, a line a batch run skips with a warning)
EVERY_DECK_WORD = dict(EXPECTED, **{
    "cr": "CReat", "gravity": "GRAvity", "fix": "Fix", "zero": "Zero", "reset": "RESet",
    "window": "Window", "hertz": "HERTZ", "2-d": "2-D", "plot": "Plot", "probe": "PRObe",
    "wall": "WALL", "vis": "VIScosity", "rol": "ROLling"})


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


def test_every_first_word_of_every_deck_resolves_as_before():
    """Issue 19: making a too-short word an error must not change what any deck under
    inputs/ means: each first word names the same command, and `run` is still no command."""
    from trubal.language.commands import command_name
    from trubal.language.syntax import tokenize
    decks = sorted((ROOT / "inputs").glob("**/*.dat"))
    assert len(decks) >= 10
    seen = set()
    for deck in decks:
        for number, line in enumerate(deck.read_text().splitlines(), start=1):
            tokens = tokenize(line)
            if not tokens:
                continue
            word = tokens[0].text.lower()
            assert word in EVERY_DECK_WORD, f"{deck}:{number}: {word!r} is new to this table"
            seen.add(word)
            if EVERY_DECK_WORD[word] is None:
                with pytest.raises(UnknownCommand):
                    command_name(tokens[0])
            else:
                assert command_name(tokens[0]) == EVERY_DECK_WORD[word], f"{deck}:{number}"
    assert {"run", "start", "c", "gain", "grid"} <= seen


@pytest.mark.parametrize("word,needs", [
    ("gai", ["GAIN needs at least 'gain'"]), ("ga", ["GAIN needs at least 'gain'"]),
    ("gri", ["GRID needs at least 'grid'"]), ("gr", ["GRID needs at least 'grid'",
                                                     "GRAvity needs at least 'gra'"]),
    ("g", ["GENerate needs at least 'gen'", "GAIN needs at least 'gain'"]),
    ("h", ["HERTZ needs at least 'hertz'", "HELP needs at least 'help'"]),
    ("hert", ["HERTZ needs at least 'hertz'"]), ("wal", ["WALL needs at least 'wall'"]),
    ("ca", ["CALL needs at least 'call'"]), ("vi", ["VIScosity needs at least 'vis'"]),
    ("2-", ["2-D needs at least '2-d'"])])
def test_a_word_shorter_than_a_commands_shortest_form_is_an_error(word, needs):
    """Issue 19 item 1: before, 'gai' was 'not a command' (a batch run skipped the line)."""
    with pytest.raises(InputError) as e:
        parse_line(f"{word} 1 1")
    assert not isinstance(e.value, UnknownCommand)
    assert e.value.message.startswith(f"'{word}' is too short: ")
    for text in needs:
        assert text in e.value.message


def test_too_short_words_inside_a_command_name_the_word_to_write():
    with pytest.raises(InputError) as e:
        parse_line("c 10 s 5")
    assert "S0 needs at least 's0'" in e.value.message and "too short" in e.value.message
    assert parse_line("pr c ch").items == (("Contacts", frozenset()), ("CHist", frozenset()))
    with pytest.raises(InputError) as e:
        parse_line("pro e1")
    assert "E11 needs at least 'e11'" in e.value.message


def test_batch_run_stops_at_a_too_short_word_and_skips_a_word_that_is_no_command(tmp_path):
    import io
    from trubal.batch import run_deck
    from trubal.session import Options
    deck = tmp_path / "d.dat"
    deck.write_text("run 8 on p.c.\nstart 40 40 40 27 12 0\ngai 1e-8 1e-3\n")
    err = io.StringIO()
    code = run_deck(str(deck), options=Options(workdir=str(tmp_path)), out=io.StringIO(),
                    err=err)
    assert code == 2
    assert f"{deck}:1:1: warning: 'run' is not a command" in err.getvalue()
    assert f"{deck}:3:1: error: 'gai' is too short: GAIN needs at least 'gain'" in \
        err.getvalue()


def _bom_deck(path):
    path.write_text("start 40 40 40 27 12 0\nrad 4 1\ndens 1000 1\nno 1e8 1 1\nsh 1e8 1 1\n"
                    "gen 5 1 1\nc 2\n", encoding="utf-8-sig")
    assert path.read_bytes().startswith(b"\xef\xbb\xbf")


def test_a_deck_with_a_byte_order_mark_runs(tmp_path):
    """Issue 19 item 6: before, the first word of a deck saved with a BOM was 'not a command'
    (skipped), and every later line failed."""
    import io
    from trubal.batch import run_deck
    from trubal.session import Options
    deck = tmp_path / "bom.dat"
    _bom_deck(deck)
    err = io.StringIO()
    code = run_deck(str(deck), options=Options(workdir=str(tmp_path)), out=io.StringIO(),
                    err=err, strict=True)
    assert code == 0, err.getvalue()
    assert "warning" not in err.getvalue() and "error" not in err.getvalue()


def test_a_byte_order_mark_in_session_lines_and_called_files(tmp_path):
    import io
    from trubal.session import Options, Session
    s = Session(out=io.StringIO(), err=io.StringIO(), options=Options(workdir=str(tmp_path)))
    s.execute("\ufeffstart 40 40 40 27 12 0")
    assert s.sim is not None
    deck = tmp_path / "called.dat"
    deck.write_text("rad 4 1\ndens 1000 1\nno 1e8 1 1\nsh 1e8 1 1\ngen 5 1 1\n",
                    encoding="utf-8-sig")
    s.execute("call called.dat")
    assert s.sim.scene.spheres.count == 5
    assert s.err.getvalue() == ""
    # the column of a word after the mark is still the one an editor shows
    with pytest.raises(InputError) as e:
        parse_line("\ufeffrad ten 1")
    assert e.value.token.column == 6


def test_a_huge_word_is_shortened_in_the_message():
    """Issue 12: a 10 MB bad word was echoed whole."""
    word = "x" * 10_000_000
    for line, where in ((word, "not a command"), ("pr " + word, "not a PRint item"),
                        ("rad " + "9" * 10_000_000 + " 1", "finite")):
        with pytest.raises(InputError) as e:
            parse_line(line)
        text = e.value.format("deck.dat:1")
        assert len(text) < 400 and where in text
        assert "... (10000000 characters)" in text


def test_an_engine_refusal_repeats_a_long_line_shortened(tmp_path):
    """The engine's refusals repeat the deck line ("in: ..."): a huge comment is cut short."""
    import io

    from trubal.batch import run_deck
    deck = tmp_path / "long.dat"
    deck.write_text("start 60 60 60 27 40 0\nc 10 ; " + "x" * 1_000_000 + "\n")
    err = io.StringIO()
    assert run_deck(str(deck), out=io.StringIO(), err=err) == 2
    text = err.getvalue()
    assert "there are no spheres" in text and "in: c 10 ; xxx" in text
    assert len(text) < 1000 and "characters)" in text


def test_whole_numbers_are_read_exactly_and_limited_to_64_bits():
    """Issue 10: an enormous cycle count was silently changed (rounded through a float)."""
    assert parse_line("c 9007199254740993").args["n"] == 9007199254740993
    assert parse_line("c 9223372036854775807").args["n"] == 2 ** 63 - 1
    assert parse_line("c 1e18").args["n"] == 10 ** 18
    assert parse_line("gen seed 2d3").args["n"] == 2000
    for text in ("9223372036854775808", "9223372036854775809", "1e19", "1e300", "-1e19"):
        with pytest.raises(InputError) as e:
            parse_line(f"c {text}")
        assert "limited to +-9223372036854775807" in e.value.message


def test_a_huge_file_name_is_shortened_in_session_messages(tmp_path):
    import io
    from trubal.session import Options, Session, SessionError
    s = Session(out=io.StringIO(), err=io.StringIO(), options=Options(workdir=str(tmp_path)))
    name = "n" * 100_000
    for line in (f"call {name}", "start 40 40 40 27 12 0", f"save {name}"):
        try:
            s.execute(line)
        except SessionError as e:
            assert len(e.format("deck.dat:1")) < 700, line[:10]
            assert "(100000 characters)" in e.message


def test_gen_seed_takes_any_count_at_once_and_refuses_a_negative_one(tmp_path):
    """Before, `gen seed 1e12` was a numpy MemoryError/ValueError traceback."""
    import io
    import time
    from trubal.session import Options, Session, SessionError
    s = Session(out=io.StringIO(), err=io.StringIO(), options=Options(workdir=str(tmp_path)))
    s.execute("start 40 40 40 27 12 0")
    t0 = time.perf_counter()
    s.execute("gen seed 1e15")
    assert time.perf_counter() - t0 < 5.0
    with pytest.raises(SessionError) as e:
        s.execute("gen seed -1")
    assert "at least 0 (got -1)" in e.value.message
    s.execute("gen seed 17")


def test_shortest_form_is_the_shortest_word_that_resolves():
    from trubal.language.commands import NAMES
    from trubal.language.syntax import resolve, shortest_form
    for name in NAMES:
        word = shortest_form(name, NAMES)
        assert resolve(word, NAMES, "command") == name
        for k in range(1, len(word)):
            with pytest.raises(InputError):
                if resolve(word[:k], NAMES, "command") == name:
                    raise AssertionError(f"{word[:k]} gives {name}")
                raise InputError("another command")
    assert [shortest_form(n, NAMES) for n in ("Start", "Stop", "Restart", "RESet", "Cycle")] == \
        ["sta", "sto", "re", "rese", "c"]
