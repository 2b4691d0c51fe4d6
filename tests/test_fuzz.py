"""Property-based fuzzing of the command language and the dispatcher (issue 7).

Every line a user can type must give either a result or one of the documented exceptions
(InputError, SessionError, EngineError, StopSession) -- never anything else.  The fast part
runs with a fixed, derandomized profile; ``-m slow`` runs a much bigger search.  Each test
prints how many inputs it tried (run with ``-s`` to see the counts).

The corpus of hand-written bad decks in tests/bad_decks/ (``*.dat`` with ``*.expected``
fragments) is run here too, through ``run_deck``.
"""
import io
import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from trubal.batch import run_deck
from trubal.engine.simulation import EngineError
from trubal.language.commands import BY_NAME, NAMES, SPECS, parse_line
from trubal.language.syntax import InputError, min_length
from trubal.session import Options, Session, SessionError, StopSession

DOCUMENTED = (InputError, SessionError, EngineError, StopSession)
COUNTS = {}


def _fast(n):
    return settings(derandomize=True, max_examples=n, deadline=None, database=None,
                    suppress_health_check=list(HealthCheck))


def _slow(n):
    return settings(max_examples=n, deadline=None, database=None,
                    suppress_health_check=list(HealthCheck))


def _count(name):
    COUNTS[name] = COUNTS.get(name, 0) + 1


@pytest.fixture(scope="module", autouse=True)
def report_counts():
    yield
    total = sum(COUNTS.values())
    print(f"\nfuzzed inputs tried: {total}  " + "  ".join(f"{k}={v}" for k, v in
                                                       sorted(COUNTS.items())))


# ---- strategies ------------------------------------------------------------------------

def _abbrev(name):
    return st.tuples(st.integers(min_length(name), len(name)), st.booleans()).map(
        lambda t: name[:t[0]].upper() if t[1] else name[:t[0]].lower())


ALL_WORDS = sorted({w for s in SPECS for w in (s.name, *s.keywords, *s.flags, *s.items,
                                                *s.choice)} | {"Seed", "All", "Gap"})
command_word = st.sampled_from(NAMES).flatmap(_abbrev)
any_word = st.sampled_from(ALL_WORDS).flatmap(_abbrev)

EDGE_NUMBERS = ["0", "-0", "1", "-1", "nan", "NaN", "-nan", "inf", "-inf", "+inf", "1e309",
                "-1e309", "1e-320", "1d5", "2D-3", "1.5e", ".", "+-1", "1e+300", "-1e300",
                "9" * 400, "0.5", "5", "6", "99999999999999999999", "1e18", "3.", ".5",
                "\u0661\u0662", "\uff11", "\u22121", "1_000", "0x10", "1e5e5", "--1"]
number = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.floats(allow_nan=False, allow_infinity=False).map(lambda v: f"{v:.6e}"),
    st.integers(-10 ** 40, 10 ** 40).map(str),
    st.integers(-6, 8).map(str),
    st.sampled_from(EDGE_NUMBERS),
)
# words that could be file names: no path separators, so the fuzz never writes outside its
# folder (the parser-only tests below use any text)
safe_text = st.text(st.characters(blacklist_characters="/\\"), min_size=1, max_size=12)
token = st.one_of(command_word, any_word, number, safe_text, st.just("="), st.just(";"))
separator = st.sampled_from([" ", "  ", ",", "=", "\t", " , ", "\u00a0", "\u3000"])


@st.composite
def token_line(draw, first=command_word, tokens=token):
    words = [draw(first)] + draw(st.lists(tokens, max_size=9))
    seps = draw(st.lists(separator, min_size=len(words), max_size=len(words)))
    line = "".join(w + s for w, s in zip(words, seps))
    if draw(st.booleans()):
        line = draw(st.sampled_from(["", " ", "\t"])) + line
    if draw(st.integers(0, 5)) == 0:
        line += "; " + draw(st.text(max_size=10))
    return line


raw_line = st.one_of(
    st.text(max_size=80),
    st.text(st.characters(min_codepoint=0, max_codepoint=0x10FFFF), max_size=40),
    st.sampled_from(["", " ", "\t", ";", "=", ",", "\x00", "\r", "\ufeff", "start\x00 1"]),
)
any_line = st.one_of(token_line(), raw_line, token_line(first=token))


def long_line(word, n):
    return word + " " + " ".join(["1"] * n)


# ---- the parser alone --------------------------------------------------------------------

def _parse(line):
    _count("parse")
    try:
        cmd = parse_line(line)
    except InputError as e:
        text = e.format("deck.dat:1")
        assert "error" in text and e.message
        return
    if cmd is not None:
        assert cmd.name in BY_NAME


@_fast(1500)
@given(st.one_of(any_line, st.text(max_size=200)))
def test_parser_never_raises_anything_else(line):
    _parse(line)


@pytest.mark.parametrize("word", ["start", "c", "gen", "pr", "grid", "help", "log", "x"])
def test_very_long_lines(word):
    for n in (0, 1, 100, 10_000, 50_000):
        _parse(long_line(word, n))
    _parse("pr " + " ".join(["s"] * 50_000))
    _parse("a" * 1_000_000)
    _parse("c " + "9" * 100_000)


# ---- the dispatcher ------------------------------------------------------------------------

@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return str(tmp_path_factory.mktemp("fuzz"))


def _session(workdir):
    return Session(out=io.StringIO(), err=io.StringIO(), options=Options(workdir=workdir))


def _execute_all(lines, workdir, tag):
    s = _session(workdir)
    try:
        for line in lines:
            _count(tag)
            try:
                s.execute(line)
            except StopSession:
                break
            except DOCUMENTED as e:
                assert str(e) or getattr(e, "message", "")
    finally:
        s.close()
    return s


# a small problem that can cycle, so that commands after it reach the engine
SETUP = ["start 40 40 40 27 12 0", "rad 4 1", "rad 5 2", "dens 1000 1", "dens 1000 2",
         "no 1e8 1 1", "sh 1e8 1 1", "fric .3 1 1", "gen 6 1 1", "gen 3 2 1", "frac .2"]


@_fast(400)
@given(st.lists(any_line, max_size=6))
def test_random_lines_on_a_fresh_session(workdir, lines):
    _execute_all(lines, workdir, "fresh")


@_fast(200)
@given(st.lists(token_line(), max_size=5))
def test_random_lines_on_a_live_problem(workdir, lines):
    # cycle counts the fuzzer writes could be huge: keep them short here (the sequence test
    # below cycles), everything else goes through as drawn
    safe = []
    for line in lines:
        cmd = None
        try:
            cmd = parse_line(line)
        except InputError:
            pass
        if cmd is not None and cmd.name == "Cycle" and abs(cmd.args.get("n", 0)) > 50:
            continue
        safe.append(line)
    _execute_all(SETUP + safe, workdir, "live")


# valid commands, with plausible and edge values, in any order
good_real = st.sampled_from(["1", "4", "0.3", "1e8", "1000", "-1e-3", "0.1", "2e-8"])
value = st.one_of(good_real, good_real, st.sampled_from(EDGE_NUMBERS[:18] + [
    "1e+300", "-1e300", "1e30", "-1e30", "1e-30", "1e-300"]))
kind = st.one_of(st.sampled_from(["1", "2"]), st.sampled_from(["0", "6", "-1", "1.5", "nan"]))


def cmd(word, *parts):
    return st.tuples(*[p if not isinstance(p, str) else st.just(p) for p in parts]).map(
        lambda t: " ".join([word, *t]))


valid_command = st.one_of(
    cmd("start", value, value, value, st.sampled_from(["0", "27", "8"]),
        st.sampled_from(["1", "12", "0", "-3", "1e12"]), st.sampled_from(["0", "1"])),
    st.just("start 40 40 40 27 12 0"),
    cmd("rad", value, kind), cmd("dens", value, kind),
    cmd("no", value, kind, kind), cmd("sh", value, kind, kind), cmd("fric", value, kind, kind),
    cmd("damp", value, value, st.sampled_from(["0", "1", "2"]), st.sampled_from(["0", "1"])),
    cmd("frac", value), cmd("grid", value, value, value, value),
    cmd("gain", value, value), cmd("mode", st.sampled_from(["0", "1", "2", "nan"])),
    cmd("c", st.integers(-2, 30).map(str)),
    cmd("c", st.integers(0, 20).map(str),
        st.sampled_from(["s0", "s11", "s22", "s33", "s1ms2", "ring", "s0 -1e5 s11"]), value),
    cmd("gen", st.sampled_from(["0", "1", "5", "40", "-1", "1e9"]), kind, kind),
    cmd("gen seed", st.sampled_from(["0", "7", "-1", "1e3"])),
    cmd("pr", st.lists(st.sampled_from(["b", "ch", "c", "c all", "c gap", "e", "g", "i", "m",
                                        "p", "s"]), min_size=1, max_size=3).map(" ".join)),
    cmd("sa", st.sampled_from(["f.sav", "", "nofolder" + os.sep + "x.sav", ".", "a\x00b"])),
    cmd("res", st.sampled_from(["f.sav", "", "missing.sav", ".", "deck.txt", "a\x00b"])),
    st.sampled_from(["new", "stop", "log on", "log off", "help", "help c", "help zz",
                     "cr 1 1 1 1 1", "fix 1 1 1 0 0 0 all", "zero", "gra 0 0 -9.8",
                     "vis 0.001", "vis 1 method closed hmax 2", "vis -1", "vis 1 method zz",
                     "vis 1 grid 1", "vis 1 hmin 2 hmax 1", "2-d", "wind 0 1 0 1 0 1"]),
)


@_fast(200)
@given(st.lists(valid_command, max_size=12), st.booleans())
def test_valid_commands_in_any_order(workdir, lines, setup_first):
    Path(workdir, "deck.txt").write_text("not a snapshot\n")
    _execute_all((SETUP if setup_first else []) + lines, workdir, "sequence")


# ---- the bigger run (pytest -m slow) -----------------------------------------------------

@pytest.mark.slow
@_slow(20_000)
@given(st.one_of(any_line, st.text(max_size=400)))
def test_parser_big(line):
    _parse(line)


@pytest.mark.slow
@_slow(3_000)
@given(st.lists(valid_command, max_size=16), st.booleans())
def test_sequences_big(workdir, lines, setup_first):
    Path(workdir, "deck.txt").write_text("not a snapshot\n")
    _execute_all((SETUP if setup_first else []) + lines, workdir, "sequence-big")


@pytest.mark.slow
@_slow(3_000)
@given(st.lists(any_line, max_size=8))
def test_fresh_big(workdir, lines):
    _execute_all(lines, workdir, "fresh-big")


# ---- the corpus of bad decks -------------------------------------------------------------

BAD = Path(__file__).parent / "bad_decks"
CORPUS = sorted(p.stem for p in BAD.glob("*.dat"))


def _expected(name):
    code, fragments = None, []
    for line in (BAD / f"{name}.expected").read_text().splitlines():
        if line.startswith("exit "):
            code = int(line.split()[1])
        elif line.strip() and not line.startswith("#"):
            fragments.append(line.strip())
    return code, fragments


def test_corpus_is_not_empty():
    assert len(CORPUS) >= 20
    for name in CORPUS:
        assert (BAD / f"{name}.expected").exists(), name


@pytest.mark.parametrize("name", CORPUS)
def test_bad_deck(tmp_path, name):
    deck = tmp_path / f"{name}.dat"
    deck.write_bytes((BAD / f"{name}.dat").read_bytes())
    out, err = io.StringIO(), io.StringIO()
    code = run_deck(str(deck), options=Options(workdir=str(tmp_path)), out=out, err=err)
    want_code, fragments = _expected(name)
    text = err.getvalue()
    assert "Traceback" not in text
    assert code == want_code, text
    for f in fragments:
        assert f.replace("DECK", str(deck)) in text, f"{f!r} not in:\n{text}"


def test_nul_in_file_names(workdir):
    """found by hand while fuzzing: a NUL in a file name gave a ValueError traceback"""
    s = _session(workdir)
    s.execute("start 40 40 40 27 12 0")
    with pytest.raises(SessionError, match="null"):
        s.execute("save a\x00b.sav")
    s = _session(workdir)
    with pytest.raises(SessionError, match="null"):
        s.execute("restart a\x00b.sav")


def test_viscosity_grid_huge(workdir):
    """A grid whose work array cannot exist is refused when it is given, not at Cycle."""
    s = _session(workdir)
    for line in SETUP:
        s.execute(line)
    with pytest.raises(DOCUMENTED, match="grid must be a whole number from 2 to 400"):
        s.execute("vis 1 grid 1e12")
    s.execute("c 5")
