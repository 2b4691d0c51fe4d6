"""The command reference in commands/: one page per command, examples that parse, an index."""
from __future__ import annotations

import re

import pytest

from trubal import help as trubal_help
from trubal.language.commands import BY_NAME, NAMES, SPECS, parse_line
from trubal.language.syntax import Command, InputError, resolve

PAGES = trubal_help.pages_dir()
INDEX = PAGES / "README.md"
# commands another engineer is adding to SPECS; their pages may come first
PENDING = {"VIScosity"}
# pages written by others: may be missing, and follow their own schedule
OPTIONAL_PAGES = {"viscosity.md"}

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
