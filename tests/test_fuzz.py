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


# ---- every numeric position of every command, and every prefix of every command word -----
# (issue 19: huge, tiny, negative, zero and non-finite values; a word shorter than a command's
# shortest form.)  Systematic, not random: each case runs on a small live problem and must
# give a result or a documented exception, and leave the problem usable.

EXTREMES = ["1e300", "-1e300", "1e19", "-1e19", str(2 ** 63), str(2 ** 63 - 1), "1e-300",
            "5e-324", "-5e-324", "-1", "-0", "0", "inf", "-inf", "nan", "1e999"]

# a value each parameter accepts on the problem SETUP makes (by parameter name)
GOOD = {"xmax": "40", "ymax": "40", "zmax": "40", "nbox": "27", "nball": "12", "nwall": "0",
        "r": "4", "isize": "1", "d": "1000", "akn": "1e8", "aks": "1e8", "amu": "0.3",
        "isurf": "1", "jsurf": "1", "frac": "0.1", "freq": "0", "imass": "0", "istiff": "0",
        "f": "0.2", "ed11": "0", "ed22": "0", "ed33": "-1e-4", "ed12": "0", "ed23": "0",
        "ed31": "0", "g": "1e-8", "edmax": "1e-3", "x": "20", "y": "20", "z": "20",
        "ix": "0", "iy": "0", "iz": "0", "irx": "0", "iry": "0", "irz": "0", "iadd": "all",
        "gx": "0", "gy": "0", "gz": "0", "gmod": "1e9", "poiss": "0.3", "k": "1",
        "x1": "0", "x2": "40", "y1": "0", "y2": "40", "z1": "0", "z2": "40", "eta": "0.001",
        "file": "sys.out"}
# per command, where the name alone is not enough: values, and lines that must come before
GOOD_BY_COMMAND = {"Cycle": {"n": "1"}, "Mode": {"n": "0"}, "GENerate": {"n": "1"},
                   "Rset": {"r": "1"}, "Iset": {"iadd": "1"}, "HERTZ": {"isize": "1"}}
CHOICE = {"Log": "off", "PRObe": "e11", "WALL": "pos"}
WALL_BASE = {"Pos": ["10", "30"], "Gain": ["1e-9"], "Nstress": ["-1e5"], "Vel": ["1"],
             "Xvel": ["0", "0"]}
SKIP = {"Start", "Restart", "SAve", "New", "Stop", "HELP", "CALL", "Plot", "PRint"}

def _forms(spec):
    """(command word, spec, lead words) for a command and its alternative form."""
    yield spec.name.lower(), spec, []
    if spec.alternative is not None:
        yield spec.name.lower(), spec.alternative, [spec.alternative.lead.lower()]


def _good(spec, prm):
    return GOOD_BY_COMMAND.get(spec.name, {}).get(prm.name, GOOD.get(prm.name, "1"))


def _numeric(spec, prm):
    # (Fix's last word is a sphere number or All)
    return prm.kind in ("real", "int") or (spec.name, prm.name) == ("Fix", "iadd")


def numeric_cases():
    """(case id, lines before, the line) for every numeric position of every command."""
    cases = []
    for top in SPECS:
        for word, spec, lead in _forms(top):
            if top.name in SKIP and top.name != "Start":
                continue
            choices = [None]
            if spec.name == "WALL":
                choices = list(WALL_BASE)
            elif spec.choice:
                choices = [CHOICE[spec.name]]
            for choice in choices:
                if spec.name == "WALL":
                    values = list(WALL_BASE[choice])
                    before = [] if choice == "Pos" else ["wall pos 10 30"]
                    slots = list(range(len(values)))
                    head = [word, choice.lower()]
                else:
                    values = [_good(spec, p) for p in spec.params]
                    before = []
                    slots = [i for i, p in enumerate(spec.params) if _numeric(spec, p)]
                    head = [word] + lead + ([choice] if choice else [])
                for i in slots:
                    for v in EXTREMES:
                        line = " ".join(head + values[:i] + [v] + values[i + 1:])
                        cases.append((f"{line}", before, line))
                numeric_kw = [k for k, p in spec.keywords.items() if p.kind in ("real", "int")]
                for k in numeric_kw:
                    for v in EXTREMES:
                        line = " ".join(head + values + [k.lower(), v])
                        cases.append((line, before, line))
    return cases


NUMERIC = numeric_cases()


def _live(workdir, fresh=False):
    """A session on SETUP's problem whose Cycles stop at their first chunk boundary (so an
    enormous count that is accepted costs 50 steps)."""
    s = Session(out=io.StringIO(), err=io.StringIO(), options=Options(workdir=workdir),
                interrupt=lambda: True)
    if not fresh:
        for line in SETUP:
            s.execute(line)
    return s


def _still_usable(s, refused):
    """After a case: PRint works; Cycle works where the case was refused (the problem is as
    SETUP left it), and gives at most a documented error where it was accepted."""
    if s.sim is None:
        return
    s.execute("pr i")
    if refused:
        s.execute("c 1")
    else:
        try:
            s.execute("c 1")
        except DOCUMENTED:
            pass
        s.execute("pr i")


def _run_case(s, before, line):
    for b in before:
        s.execute(b)
    try:
        s.execute(line)
    except StopSession:
        return False
    except DOCUMENTED as e:
        text = e.format("deck.dat:1") if hasattr(e, "format") else str(e)
        assert text and "Traceback" not in text
        return True
    return False


START_CASES = [c for c in NUMERIC if c[2].startswith("start ")]
LIVE_CASES = [c for c in NUMERIC if not c[2].startswith("start ")]


def test_every_numeric_position_is_tried():
    """The table above covers every real and int parameter and keyword of every command."""
    tried = {line.split()[0] for _, _, line in NUMERIC}
    want = {s.name.lower() for s in SPECS if s.name not in SKIP or s.name == "Start"}
    assert want - {"log", "probe", "new", "zero", "reset", "2-d"} <= tried
    positions = 0
    for top in SPECS:
        for _, spec, _ in _forms(top):
            if top.name not in SKIP or top.name == "Start":
                numeric = [p for p in spec.params if _numeric(spec, p)] + [
                    p for p in spec.keywords.values() if p.kind in ("real", "int")]
                positions += len(numeric) if spec.name != "WALL" else sum(
                    map(len, WALL_BASE.values()))
    assert len(NUMERIC) == positions * len(EXTREMES)


def _start_case(workdir, before, line):
    s = _live(workdir, fresh=True)
    try:
        refused = _run_case(s, before, line)
        if not refused:
            for follow in SETUP[1:] + ["pr i", "c 1"]:
                try:
                    s.execute(follow)
                except DOCUMENTED:
                    pass
    finally:
        s.close()


def test_extreme_values_in_every_position_of_start(workdir):
    """Start with a huge, tiny or non-finite value anywhere: a message, and where it is
    accepted, the rest of the set-up runs or is refused with a message."""
    failed = []
    for case_id, before, line in START_CASES:
        _count("extreme-start")
        try:
            _start_case(workdir, before, line)
        except Exception as e:
            failed.append(f"{line!r}: {type(e).__name__}: {str(e)[:200]}")
    assert not failed, "\n".join(failed)


def test_extreme_values_in_every_numeric_position(workdir):
    failed = []
    s = _live(workdir)
    try:
        for case_id, before, line in LIVE_CASES:
            _count("extreme")
            try:
                refused = _run_case(s, before, line)
                _still_usable(s, refused and not before)
            except Exception as e:       # report the case, not only the exception
                failed.append(f"{line!r}: {type(e).__name__}: {str(e)[:200]}")
                refused = False
            if not refused or before:
                s.close()
                s = _live(workdir)
    finally:
        s.close()
    assert not failed, "\n".join(failed)


def _sample_line(spec):
    if spec.name == "WALL":
        return "pos 10 30"
    if spec.choice:
        return CHOICE.get(spec.name, spec.choice[0].lower())
    if spec.items:
        return spec.items[0].lower()
    return " ".join(_good(spec, p) for p in spec.params if not p.optional or p.kind != "text")


def test_every_prefix_of_every_command_word(workdir):
    """Each prefix of each command word names a command or is refused with a message naming
    one (never 'not a command', which a batch run would skip), and runs like any line."""
    from trubal.language.commands import UnknownCommand
    from trubal.language.syntax import Token
    try:
        from trubal.language.commands import command_name
    except ImportError:             # (before issue 19: the check above is the one that counts)
        command_name = None
    s = _live(workdir)
    try:
        for spec in SPECS:
            if spec.name in ("Restart", "CALL", "SAve", "VTK", "HELP"):
                args = ""            # (no file written or read; HELP pages are long)
            else:
                args = _sample_line(spec)
            for k in range(1, len(spec.name) + 1):
                word = spec.name[:k]
                for w in (word.lower(), word.upper()):
                    _count("prefix")
                    line = f"{w} {args}".strip()
                    try:
                        parse_line(w)
                    except UnknownCommand as e:
                        raise AssertionError(f"{w!r} begins {spec.name} but is 'not a "
                                             f"command': {e.message}") from None
                    except InputError:
                        pass              # (too short, ambiguous, or arguments missing)
                    if command_name is None:
                        continue
                    try:
                        name = command_name(Token(w, 1))
                    except UnknownCommand as e:
                        raise AssertionError(f"{w!r} begins {spec.name} but is 'not a "
                                             f"command': {e.message}") from None
                    except InputError as e:
                        assert spec.name in e.message or "ambiguous" in e.message, e.message
                        continue
                    if name != spec.name:
                        continue
                    refused = _run_case(s, [], line)
                    if s.sim is None or not refused:
                        s.close()
                        s = _live(workdir)
                    else:
                        _still_usable(s, True)
    finally:
        s.close()
