"""`help`: exit status, pages rendered for the terminal (plain when piped, paged when long on a
terminal), and a command list whose shortest forms are those the parser accepts."""
from __future__ import annotations

import io
import os
import re
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from trubal.cli import main
from trubal.language.commands import NAMES
from trubal.language.syntax import InputError, min_length, resolve
from trubal.session import Session

TRUBAL = str(Path(sys.executable).with_name("trubal"))
# a raw Markdown pipe-table row, e.g. "| Parameter | Meaning |" or "| --- | --- |"
TABLE_ROW = re.compile(r"^\s*\|.*\|\s*$", re.M)
RULE_ROW = re.compile(r"\|\s*:?-{3,}")


def help_cli(*args):
    try:
        runner = CliRunner(mix_stderr=False)     # click 8.1 mixes stderr in by default
    except TypeError:
        runner = CliRunner()
    return runner.invoke(main, ["help", *args])


# ----- exit status ------------------------------------------------------------------------

def test_unknown_word_exits_2_with_the_message_on_stderr():
    r = help_cli("zz")
    assert r.exit_code == 2
    assert r.stdout == ""
    assert "error: 'zz' is not a command" in r.stderr
    assert "suggestion: type 'help' for the list of commands" in r.stderr


def test_ambiguous_word_exits_2_with_the_forms_to_use():
    r = help_cli("s")
    assert r.exit_code == 2
    assert "'s' is ambiguous: it could be Start, Stop" in r.stderr
    assert "suggestion: sta... or sto..." in r.stderr


def test_near_miss_gets_a_suggestion():
    r = help_cli("cycel")
    assert r.exit_code == 2
    assert "did you mean Cycle?" in r.stderr


def test_known_words_exit_0():
    for args in ([], ["cycle"], ["fra"], ["2-d"]):
        r = help_cli(*args)
        assert r.exit_code == 0, (args, r.stderr)
        assert r.stderr == ""


def test_pages_not_installed_is_a_message_with_exit_1(monkeypatch):
    import trubal.help
    monkeypatch.setattr(trubal.help, "PAGES_PACKAGE", "trubal.no_such_pages")
    r = help_cli("cycle")
    assert r.exit_code == 1
    assert "the command pages (package trubal.no_such_pages) are not installed" in r.stderr
    assert "Traceback" not in r.stderr + r.stdout


def test_unknown_word_in_a_deck_is_an_error():
    s = Session(io.StringIO(), io.StringIO())
    with pytest.raises(InputError, match="'zz' is not a command"):
        s.execute("help zz")


# ----- rendering when not a terminal ------------------------------------------------------

def test_piped_page_is_rendered_text():
    r = help_cli("cycle")
    text = r.stdout
    assert "```" not in text
    assert not TABLE_ROW.search(text), TABLE_ROW.search(text).group(0)
    assert "\x1b" not in text
    assert "## " not in text
    # the page's prose, a table cell and a line of its example are all there
    assert "Runs calculation steps" in text
    assert "number of steps (whole number >= 0)" in text
    assert "cycle 250 S1MS2=-1.0e5" in text
    assert not any(line != line.rstrip() for line in text.splitlines())


@pytest.mark.parametrize("name", ["PRint", "VIScosity", "HELP", "2-D"])
def test_pages_with_tables_and_code_lose_their_markup(name):
    r = help_cli(name)
    assert r.exit_code == 0
    assert "```" not in r.stdout and not RULE_ROW.search(r.stdout)
    assert name in r.stdout


def test_help_in_a_session_is_rendered():
    out = io.StringIO()
    s = Session(out, io.StringIO())
    s.execute("help c")
    text = out.getvalue()
    assert "Runs calculation steps" in text
    assert "```" not in text and not TABLE_ROW.search(text) and "\x1b" not in text


# ----- the command list -------------------------------------------------------------------

def listed_forms(text):
    """(name, form) pairs of the list under the header."""
    body = text.split("\n\n", 1)[1]
    pairs = re.findall(r"(\S+)\s+(\S+)", body)
    return pairs


def test_list_shows_every_command_with_a_form_the_parser_takes():
    text = help_cli().stdout
    pairs = listed_forms(text)
    assert [n for n, _ in pairs] == NAMES
    for name, form in pairs:
        assert resolve(form, NAMES, "command") == name, (name, form)
        shorter = form[:-1]
        if not shorter:
            continue
        try:
            got = resolve(shorter, NAMES, "command")
        except InputError:
            continue
        assert got != name, f"{name}: {shorter!r} is accepted, shorter than the listed {form!r}"


def test_header_names_the_capitals_that_commands_share():
    text = help_cli().stdout
    header = text.split("\n\n", 1)[0].replace("\n", " ")
    assert "capital letters are the shortest abbreviation" not in header
    for shared in ("s: Start, Stop", "r: Restart, Rset", "n: New, Normal"):
        assert shared in header
    # a command listed with more letters than its capitals is named there
    for name, form in listed_forms(text):
        if len(form) > min_length(name):
            assert name in header, name


# ----- on a terminal ----------------------------------------------------------------------

pexpect = pytest.importorskip("pexpect")


def spawn_help(tmp_path, word, rows, cli=True):
    """`trubal help WORD` on a pseudo-terminal of ``rows`` lines, with a pager that says so
    (cli=False: trubal.help.show alone, which `trubal help` and the session's HELP call)."""
    pager = tmp_path / "pager.sh"
    pager.write_text("#!/bin/sh\necho PAGER-RAN\ncat\n")
    pager.chmod(0o755)
    env = dict(os.environ, PAGER=str(pager), TERM="xterm", COLUMNS="100", LINES=str(rows))
    env.pop("NO_COLOR", None)
    if cli:
        command, args = TRUBAL, ["help", word]
    else:
        command, args = sys.executable, ["-c", "import sys; from trubal.help import help_text, "
                                         "show; show(help_text(sys.argv[1]))", word]
    child = pexpect.spawn(command, args, cwd=str(tmp_path), env=env, encoding="utf-8",
                          dimensions=(rows, 100), timeout=60)
    text = child.read()
    child.close()
    return child.exitstatus, text


def test_long_page_on_a_terminal_goes_through_the_pager(tmp_path):
    code, text = spawn_help(tmp_path, "cycle", 20)
    assert code == 0
    assert "PAGER-RAN" in text
    assert "Runs calculation steps" in text
    assert "```" not in text and not RULE_ROW.search(text)


def test_short_page_on_a_terminal_is_printed_styled(tmp_path):
    code, text = spawn_help(tmp_path, "zero", 80, cli=False)
    assert code == 0
    assert "PAGER-RAN" not in text
    assert "Stops every sphere" in text
    assert "\x1b[" in text           # styled for the terminal
    assert "```" not in text


def test_help_in_a_deck_run_on_a_terminal_never_opens_the_pager(tmp_path):
    deck = tmp_path / "helpme.dat"
    deck.write_text("help cycle\n")
    pager = tmp_path / "pager.sh"
    pager.write_text("#!/bin/sh\necho PAGER-RAN\ncat\n")
    pager.chmod(0o755)
    env = dict(os.environ, PAGER=str(pager), TERM="xterm", COLUMNS="100", LINES="20")
    child = pexpect.spawn(TRUBAL, ["run", str(deck)], cwd=str(tmp_path), env=env,
                          encoding="utf-8", dimensions=(20, 100), timeout=60)
    text = child.read()
    child.close()
    assert child.exitstatus == 0
    assert "Runs calculation steps" in text
    assert "PAGER-RAN" not in text


def test_page_to_an_ascii_stream_replaces_what_it_cannot_hold():
    raw = io.BytesIO()
    out = io.TextIOWrapper(raw, encoding="ascii")
    Session(out, io.StringIO()).execute("help cycle")
    out.flush()
    assert b"Runs calculation steps" in raw.getvalue()
