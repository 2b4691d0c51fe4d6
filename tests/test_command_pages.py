"""The command reference in commands/: one page per command, examples that parse, an index."""
from __future__ import annotations

import re

import pytest

from trubal import help as trubal_help
from trubal.language.commands import BY_NAME, NAMES, SPECS, parse_line
from trubal.language.syntax import Command, InputError, min_length, resolve

PAGES = trubal_help.pages_dir()
INDEX = PAGES / "README.md"
# commands another engineer is adding to SPECS; their pages may come first
PENDING = set()
# pages written by others: may be missing, and follow their own schedule
OPTIONAL_PAGES = set()

UNAVAILABLE_NOTE = ("Not available yet in this version: trubal recognises the command and "
                    "answers with a message")

FENCE = re.compile(r"^```(\w*)\s*$")

# the commands whose pages this reference owns (a pending extension brings its own page)
OWN = [n for n in NAMES if n not in PENDING]


def page_names():
    return sorted(p.name for p in PAGES.glob("*.md") if p.name != INDEX.name)


def first_line(path):
    return path.read_text().splitlines()[0] if path.read_text() else ""


def trubal_blocks(text):
    """The lines of every ```trubal block, with their line numbers in the page."""
    blocks, current, lang = [], None, None
    for number, line in enumerate(text.splitlines(), start=1):
        m = FENCE.match(line.strip())
        if current is None:
            if m:
                lang = m.group(1)
                current = []
        elif line.strip() == "```":
            if lang == "trubal":
                blocks.append(current)
            current = None
        else:
            current.append((number, line))
    assert current is None, "a code block is not closed"
    return blocks


def sections(text):
    return {line[3:].strip() for line in text.splitlines() if line.startswith("## ")}


def test_pages_folder_exists():
    assert PAGES.is_dir(), PAGES
    assert INDEX.exists(), "commands/README.md (the index) is missing"


@pytest.mark.parametrize("name", NAMES)
def test_every_command_has_a_page(name):
    f = trubal_help.page_file(name)
    if name in PENDING and f.name in OPTIONAL_PAGES and not f.exists():
        pytest.skip(f"{f.name} is written separately and not here yet")
    assert f.exists(), f"{name}: no page {f.name}"
    assert first_line(f) == f"# {name}", f"{f.name}: first line must be '# {name}'"


@pytest.mark.parametrize("name", OWN)
def test_page_sections(name):
    f = trubal_help.page_file(name)
    text = f.read_text()
    have = sections(text)
    for want in ("Syntax", "Example", "Differences from TRUBAL 1.51"):
        assert want in have, f"{f.name}: no '## {want}' section"
    # the usage of the command table appears in the Syntax section (its first form)
    usage = BY_NAME[name].usage.split("   ")[0].strip()
    assert usage.split()[0] in text.split("## Syntax", 1)[1], f"{f.name}: usage not shown"
    n = len(text.splitlines())
    assert 15 <= n <= 70, f"{f.name}: {n} lines; keep pages concise"


@pytest.mark.parametrize("name", OWN)
def test_shortest_form_stated_and_true(name):
    """The page names a shortest form, and that word really resolves to this command."""
    text = trubal_help.page_file(name).read_text()
    m = re.search(r"Shortest form: `([^`]+)`", text)
    assert m, f"{name}: the page does not state 'Shortest form: `...`'"
    word = m.group(1)
    assert resolve(word, NAMES, "command") == name, f"{name}: '{word}' is not its abbreviation"
    # and nothing shorter is accepted (it is the shortest form)
    for k in range(1, len(word)):
        try:
            got = resolve(word[:k], NAMES, "command")
        except InputError:
            continue
        assert got != name, f"{name}: '{word[:k]}' also works, shorter than '{word}'"


@pytest.mark.parametrize("name", OWN)
def test_unavailable_commands_say_so(name):
    text = trubal_help.page_file(name).read_text()
    lead = "\n".join(text.splitlines()[:4])
    if BY_NAME[name].available:
        assert UNAVAILABLE_NOTE not in text, f"{name} is available but its page says it is not"
    else:
        assert UNAVAILABLE_NOTE in lead, f"{name}: not available, and the page must say so at the top"


@pytest.mark.parametrize("page", page_names())
def test_every_page_names_a_command(page):
    path = PAGES / page
    line = first_line(path)
    assert line.startswith("# "), f"{page}: first line must be '# <command name>'"
    name = line[2:].strip()
    if page in OPTIONAL_PAGES:
        assert name in NAMES or name in PENDING, f"{page}: '{name}' is no command"
    else:
        assert name in NAMES, f"{page}: '{name}' is no command in SPECS"
    # the page is the file help would look up for that name
    assert trubal_help.page_file(name).name == page, f"{page}: help looks for " \
        f"{trubal_help.page_file(name).name}"


def test_optional_pages_when_present():
    for page in OPTIONAL_PAGES:
        path = PAGES / page
        if not path.exists():
            continue
        name = first_line(path)[2:].strip()
        assert name in NAMES or name in PENDING, f"{page}: '{name}'"


@pytest.mark.parametrize("page", page_names() + [INDEX.name])
def test_trubal_examples_parse(page):
    text = (PAGES / page).read_text()
    blocks = trubal_blocks(text)
    if page != INDEX.name and page not in OPTIONAL_PAGES:
        assert blocks and any(any(line.strip() for _, line in b) for b in blocks), \
            f"{page}: no ```trubal example"
    for block in blocks:
        for number, line in block:
            try:
                cmd = parse_line(line)
            except InputError as e:
                raise AssertionError(f"{page}:{number}: example does not parse: {line!r}\n"
                                     f"{e.format()}") from None
            if not line.strip() or line.strip().startswith(";"):
                continue
            assert isinstance(cmd, Command), f"{page}:{number}: {line!r} gave {cmd!r}"


def test_example_parser_check_can_fail():
    """The example check above really rejects a wrong line (a guard on the guard)."""
    with pytest.raises(InputError):
        parse_line("GRID zero 0 0")
    with pytest.raises(InputError):
        parse_line("s 1 1 1 1 1")      # ambiguous: Start or Stop


def test_examples_of_a_page_use_that_command():
    """Each page's example includes at least one line of its own command."""
    for name in OWN:
        text = trubal_help.page_file(name).read_text()
        used = {parse_line(line).name for b in trubal_blocks(text) for _, line in b
                if parse_line(line) is not None}
        assert name in used, f"{name}: its example never uses {name} (uses {sorted(used)})"


@pytest.mark.parametrize("name", NAMES)
def test_help_text_returns_the_page(name):
    if not trubal_help.page_file(name).exists() and name in PENDING:
        pytest.skip(f"no page for {name} yet")
    assert trubal_help.help_text(name) == trubal_help.page_file(name).read_text()


def test_help_text_accepts_abbreviations():
    assert trubal_help.help_text("fra") == trubal_help.page_file("FRAction").read_text()
    assert trubal_help.help_text("c") == trubal_help.page_file("Cycle").read_text()


def test_help_without_word_lists_every_command():
    text = trubal_help.help_text("")
    words = set(text.split())
    missing = [n for n in NAMES if n not in words]
    assert not missing, f"help lists no {missing}"


def index_rows():
    rows = {}
    for line in INDEX.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) < 4 or not line.startswith("|"):
            continue
        m = re.match(r"\[([^\]]+)\]\(([^)]+)\)", cells[0])
        if m:
            rows[m.group(1)] = (m.group(2), cells[1].strip("`"), cells[2], cells[3])
    return rows


def test_index_lists_every_command():
    rows = index_rows()
    missing = [n for n in OWN if n not in rows]
    assert not missing, f"README.md does not list {missing}"
    for name, (link, short, summary, avail) in rows.items():
        assert name in NAMES or name in PENDING, f"README.md lists unknown command {name}"
        assert (PAGES / link).exists() or link in OPTIONAL_PAGES, f"README.md: broken link {link}"
        if name in BY_NAME:
            assert link == trubal_help.page_file(name).name, f"README.md: {name} -> {link}"
            assert resolve(short, NAMES, "command") == name, \
                f"README.md: shortest form {short!r} does not give {name}"
            _shortest(short, name)      # and nothing shorter gives it
            want = "yes" if BY_NAME[name].available else "no"
            assert avail.lower() == want, f"README.md: {name} available should be {want}"
        assert summary, f"README.md: {name} has no summary"


def test_index_is_not_a_command_page():
    assert "README.md" not in page_names()
    assert first_line(INDEX) not in {f"# {n}" for n in NAMES}


def test_links_between_pages_resolve():
    for page in page_names() + [INDEX.name]:
        for link in re.findall(r"\]\(([^)#]+\.md)\)", (PAGES / page).read_text()):
            assert (PAGES / link).exists() or link in OPTIONAL_PAGES, \
                f"{page}: link to missing page {link}"


def test_specs_and_names_agree():
    assert [s.name for s in SPECS] == NAMES


# ---- every statement about shortest forms and abbreviations matches the parser (issue 19) ----

README = PAGES.parent / "README.md"
_LINK = r"\[([^\]]+)\]\([^)]*\)"


def _fails(word, names):
    try:
        resolve(word, names, "word")
    except InputError as e:
        return e.message
    return None


def _false(text):
    raise AssertionError(text)


def _gives(word, names=NAMES):
    """The name ``word`` resolves to, or None where it is refused."""
    return None if _fails(word, names) else resolve(word, names, "word")


def _ambiguous(word, *between):
    msg = _fails(word, NAMES)
    assert msg and "ambiguous" in msg, f"'{word}' is not ambiguous: {msg or _gives(word)}"
    for name in between:
        assert name in msg, f"'{word}': {msg} (expected {name})"


def _too_short(word, *begun):
    msg = _fails(word, NAMES)
    assert msg and "too short" in msg, f"'{word}' is not refused as too short: {msg}"
    for name in begun:
        assert name in msg, f"'{word}': {msg} (expected {name})"


def _shortest(word, name, names=NAMES):
    assert _gives(word, names) == name, f"'{word}' does not give {name}: {_fails(word, names)}"
    for k in range(1, len(word)):
        got = _gives(word[:k], names)
        assert got != name, f"'{word[:k]}' also gives {name}, shorter than '{word}'"


def _words_of(spec):
    words = list(spec.choice) + list(spec.flags) + list(spec.items) + list(spec.keywords)
    if spec.alternative is not None:
        words.append(spec.alternative.lead)
    for flags in spec.item_flags.values():
        words += list(flags)
    return words


def abbreviation_claims(text, name):
    """(statement, check) for each statement about an abbreviation in a page's text; ``name``
    is the page's command (None for an index)."""
    flat = re.sub(r"\s*\n\s*", " ", text)
    claims = []

    def claim(m, check):
        claims.append((m.group(0), check))

    for m in re.finditer(r"Shortest form: `([^`]+)`( \(the whole word)?", flat):
        def check(m=m):
            _shortest(m.group(1), name)
            if m.group(2):
                assert m.group(1).lower() == name.lower(), f"'{m.group(1)}' is not all of {name}"
        claim(m, check)
    for m in re.finditer(r"`([^`]+)`(?: and `([^`]+)`)? (?:alone )?(?:is|are) ambiguous with "
                         + _LINK, flat):
        claim(m, lambda m=m: [_ambiguous(w, name, m.group(3)) for w in m.group(1, 2) if w])
    for m in re.finditer(r"\(`([^`]+)` is " + _LINK, flat):
        claim(m, lambda m=m: _gives(m.group(1)) == m.group(2) or
              _false(f"'{m.group(1)}' is not {m.group(2)}"))
    for m in re.finditer(r"`([^`]+)` begins (?:both `([^`]+)` and )?" + _LINK, flat):
        claim(m, lambda m=m: _too_short(m.group(1), name, m.group(3)))
    for m in re.finditer(r"`([^`]+)` also abbreviates " + _LINK +
                         r"(?: \(whose shortest form is `([^`]+)`\))?", flat):
        def check(m=m):
            _ambiguous(m.group(1), name, m.group(2))
            if m.group(3):
                _shortest(m.group(3), m.group(2))
        claim(m, check)
    for m in re.finditer(r"The capitals say `([^`]+)`", flat):
        claim(m, lambda m=m: m.group(1) == name[:min_length(name)] or
              _false(f"{name}'s capitals are not {m.group(1)}"))
    for m in re.finditer(r"(?:Items may be shortened to their capitals|Items|keywords): "
                         r"`([^`]+)`", flat):
        def check(m=m):
            spec = BY_NAME[name]
            words = list(spec.items or spec.choice)
            given = m.group(1).split()
            assert len(given) == len(words), f"{name}: {given} for {words}"
            for short, word in zip(given, words):
                _shortest(short, word, words)
        claim(m, check)
    for m in re.finditer(r"`(\w+)` may be shortened to `(\w+)`", flat):
        claim(m, lambda m=m: _gives(m.group(2), _words_of(BY_NAME[name])) == m.group(1) or
              _false(f"'{m.group(2)}' is not {m.group(1)}"))
    for m in re.finditer(r"`(\w+)` must be written in full", flat):
        claim(m, lambda m=m: _shortest(m.group(1), m.group(1), _words_of(BY_NAME[name])))
    for m in re.finditer(r"keywords are written in full|keywords may come in any order, spelled "
                         r"out in full|one component per command, written in full", flat):
        def check(m=m):
            for w in _words_of(BY_NAME[name]):
                if w != "Seed":
                    _shortest(w, w, _words_of(BY_NAME[name]))
        claim(m, check)
    # the indexes: `s` and `st` (Start, Stop) / (`s`, `st`: Start and Stop; ...)
    for m in re.finditer(r"((?:`[a-z0-9-]{1,6}`(?:,| and) )*`[a-z0-9-]{1,6}`):? \(?([A-Z]\w*)"
                         r"(?:,| and) ([A-Z]\w*)\)? ?(?=[;)]| are ambiguous| is ambiguous|,? it "
                         r"is ambiguous)", flat):
        if not {m.group(2), m.group(3)} <= set(NAMES):
            continue
        claim(m, lambda m=m: [_ambiguous(w, m.group(2), m.group(3))
                              for w in re.findall(r"`([^`]+)`", m.group(1))])
    for m in re.finditer(r"so (\w+) needs `([^`]+)`((?:,? (?:and )?\w+ `[^`]+`)*)", flat):
        pairs = [(m.group(1), m.group(2))] + re.findall(r"(\w+) `([^`]+)`", m.group(3))
        claim(m, lambda pairs=pairs: [_shortest(w, n) for n, w in pairs])
    for m in re.finditer(r"shorter than a command's shortest form \(((?:`[^`]+`,? ?)+)\)", flat):
        claim(m, lambda m=m: [_too_short(w) for w in re.findall(r"`([^`]+)`", m.group(1))])
    for m in re.finditer(r"its shortest form \(((?:`[^`]+` [A-Z][\w-]*,? ?)+)\)", flat):
        claim(m, lambda m=m: [_shortest(w, n) for w, n in
                              re.findall(r"`([^`]+)` ([A-Z][\w-]*)", m.group(1))])
    for m in re.finditer(r"\(`([^`]+)` is `([^`]+)`\)", flat):
        claim(m, lambda m=m: (" ".join([parse_line(m.group(1)).name] +
                                       [i for i, _ in parse_line(m.group(1)).items]) ==
                              m.group(2)) or _false(m.group(0)))
    return claims


# words that mark a statement about abbreviations: each sentence with one must be checked
_TOPIC = re.compile(r"shortest form|shortened|ambiguous|\bin full\b|too short|capitals say", re.I)


def _sentences(text):
    flat = re.sub(r"\s*\n\s*", " ", text)
    # (a sentence that names no word, "an ambiguous word gets a message", claims nothing)
    return [s for s in re.split(r"(?<=\.)\s+(?=[A-Z`|#])", flat) if _TOPIC.search(s)
            and "`" in s]


ABBREVIATION_PAGES = [(p.name, p) for p in sorted(PAGES.glob("*.md"))] + [("../README.md",
                                                                            README)]


@pytest.mark.parametrize("page,path", ABBREVIATION_PAGES, ids=[p for p, _ in ABBREVIATION_PAGES])
def test_every_statement_about_abbreviations_is_true(page, path):
    """Issue 19: the pages said `r` was Restart's shortest form (it is ambiguous). Every
    statement about a shortest form or an abbreviation is read from the page and checked with
    the parser; a sentence on the subject that no pattern here reads fails, so that a new one
    is either written in a checked form or taught to this test."""
    text = path.read_text()
    name = None
    if path.parent == PAGES and path != INDEX:
        name = first_line(path)[2:].strip()
    claims = abbreviation_claims(text, name)
    for statement, check in claims:
        try:
            check()
        except AssertionError as e:
            raise AssertionError(f"{page}: {statement!r} is false: {e}") from None
    read = [s for s, _ in claims]
    for sentence in _sentences(text):
        if "|" in sentence and sentence.lstrip().startswith("|"):
            continue      # a table: the index's table is checked by test_index_lists_every_command
        assert any(r in sentence for r in read), f"{page}: no check reads {sentence!r}"


def test_abbreviation_checks_can_fail():
    """The checker rejects wrong statements (a guard on the guard)."""
    wrong = ["Shortest form: `r`.", "Shortest form: `s` (`n` alone is ambiguous with "
             "[New](new.md)).", "`re` also abbreviates [Restart](restart.md) (whose shortest "
             "form is `r`)", "(`c` is [CALL](call.md))", "The capitals say `ST`"]
    for text in wrong:
        claims = abbreviation_claims(text, "Restart" if "`r`." in text else "Start")
        assert claims, text
        with pytest.raises(AssertionError):
            for _, check in claims:
                check()
    assert abbreviation_claims("Shortest form: `sta`.", "Start")[0][1]() is None
    with pytest.raises(AssertionError):
        abbreviation_claims("Shortest form: `star`.", "Start")[0][1]()


def test_the_readme_first_session_is_make_demo_then_the_session():
    """Issue 19 item 15: the first session asked for `make test` again before the REPL."""
    text = README.read_text()
    section = text.split("## A first session", 1)[1].split("\n## ", 1)[0]
    first = section.split("```sh", 1)[1].split("```", 1)[0].split()
    assert first[:2] == ["make", "demo"] and "test" not in first, first
    assert first[-1].endswith("trubal"), first


def test_no_page_calls_an_available_command_unavailable():
    """Issue 19 item 15: print.md said Window was not available (it works)."""
    for page in page_names() + [INDEX.name]:
        flat = re.sub(r"\s*\n\s*", " ", (PAGES / page).read_text())
        for m in re.finditer(r"\[(\w[\w-]*)\]\([^)]*\)(?: command)? is not available", flat):
            assert not BY_NAME[m.group(1)].available, f"{page}: {m.group(0)!r}"


def test_log_before_restart_is_accepted_as_the_pages_say(tmp_path):
    """Issue 19 item 15: restart.md and log.md said a Log line before Restart is refused."""
    import io
    from trubal.session import Options, Session
    s = Session(out=io.StringIO(), err=io.StringIO(), options=Options(workdir=str(tmp_path)))
    for line in ("start 40 40 40 27 12 0", "rad 4 1", "dens 1000 1", "gen 3 1 1", "save a.sav"):
        s.execute(line)
    s.close()
    s = Session(out=io.StringIO(), err=io.StringIO(), options=Options(workdir=str(tmp_path)))
    s.execute("log on")
    s.execute("restart a.sav")
    assert s.sim.scene.spheres.count == 3
    s.close()
    for page in ("restart.md", "log.md"):
        flat = re.sub(r"\s*\n\s*", " ", (PAGES / page).read_text())
        for sentence in re.split(r"(?<=\.)\s+", flat):
            if "Log" in sentence and "Restart" in sentence:
                assert "refused" not in sentence and "refuse" not in sentence, \
                    f"{page}: {sentence!r}"


def test_the_wall_example_does_not_chatter_on_the_thesis_sample(tmp_path):
    """Issue 19 item 15: the WALL page's values made the walls chatter on the thesis sample.
    Runs the compaction deck, then the page's example; over its last 500 steps the top wall's
    y velocity must keep its sign and its stress stay within 1% of the Nstress target."""
    import io
    import shutil

    import numpy as np

    from trubal.batch import run_deck
    from trubal.session import Options, Session
    deck = PAGES.parent / "inputs" / "compaction.dat"
    shutil.copy(deck, tmp_path / deck.name)
    assert run_deck(str(tmp_path / deck.name), options=Options(workdir=str(tmp_path)),
                    out=io.StringIO(), err=io.StringIO()) == 0
    lines = [line for b in trubal_blocks((PAGES / "wall.md").read_text()) for _, line in b]
    cycle = [line for line in lines if parse_line(line).name == "Cycle"]
    target = next(parse_line(line).args["v1"] for line in lines
                  if parse_line(line).name == "WALL" and parse_line(line).args["choice"]
                  == "Nstress")
    s = Session(out=io.StringIO(), err=io.StringIO(), options=Options(workdir=str(tmp_path)))
    for line in lines:
        if line not in cycle:
            s.execute(line)
    n = parse_line(cycle[0]).args["n"]
    walls = s.sim.scene.walls
    stress, velocity = [], []
    for _ in range(n):
        s.execute("c 1")
        stress.append(walls.stress[1])
        velocity.append(walls.velocity[1])
    last_v, last_s = np.array(velocity[-500:]), np.array(stress[-500:])
    flips = int(np.sum(np.diff(np.sign(last_v)) != 0))
    assert flips == 0, f"the top wall's velocity changed sign {flips} times in 500 steps"
    assert np.all(np.abs(last_s / target - 1.0) < 0.01), (last_s.min(), last_s.max())
