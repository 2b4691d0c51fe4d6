"""`help` and `help WORD`: the command list, and the page of one command.

The pages are the Markdown files of the top-level folder commands/, installed as the package
trubal.pages (see pyproject.toml), so importlib.resources finds them in an editable install and
in a wheel alike.  A page is rendered for the terminal by rich; on an interactive terminal a
page longer than the screen goes through the pager (click's: $PAGER, or less)."""
from __future__ import annotations

import sys
import textwrap
from importlib import resources

from .language.commands import NAMES
from .language.syntax import Token, matches, min_length, resolve, shortest_form

PAGES_PACKAGE = "trubal.pages"
PER_ROW = 4


class MissingPage(LookupError):
    """A command whose page is not installed."""


def pages_dir():
    """The folder of the pages: commands/ of the checkout in an editable install, the package's
    own copy in a wheel (a pathlib.Path whenever the pages are plain files)."""
    return resources.files(PAGES_PACKAGE)


def page_file(name: str):
    return pages_dir() / (name.lower().replace("-", "") + ".md")


def shortest_forms() -> dict[str, str]:
    """Each command and the shortest form of it that the parser accepts, in lower case."""
    return {n: shortest_form(n, NAMES).lower() for n in NAMES}


def command_list() -> str:
    forms = shortest_forms()
    shared, seen = [], set()
    for n in NAMES:
        capitals = n[:min_length(n)]
        if len(forms[n]) > len(capitals) and capitals.upper() not in seen:
            seen.add(capitals.upper())
            sharing = [m for m in NAMES if matches(capitals, m)]
            shared.append(f"{capitals.lower()}: {', '.join(sharing)}")
    intro = ("Commands and the shortest form of each that trubal accepts ('help WORD' shows "
             "one's page). The manual's capital letters are that form, except where commands "
             f"share them and more letters are needed ({'; '.join(shared)}).")
    lines = textwrap.wrap(intro, 88) + [""]
    cells = [f"{n:10s} {forms[n]:6s}" for n in NAMES]
    for i in range(0, len(cells), PER_ROW):
        lines.append("  " + "  ".join(cells[i:i + PER_ROW]).rstrip())
    return "\n".join(lines)


def help_text(word: str = "", token: Token | None = None) -> str:
    """The command list (no word), or the Markdown page of the command ``word`` abbreviates.
    Raises InputError for a word that is no command or is ambiguous, MissingPage for a command
    without an installed page."""
    if not word:
        return command_list()
    name = resolve(word, NAMES, "command", token)
    try:
        f = page_file(name)
    except ModuleNotFoundError:     # an install made before the pages became a package
        raise MissingPage(f"the command pages (package {PAGES_PACKAGE}) are not installed "
                          "with this trubal; reinstall it (pip install .)") from None
    if not f.is_file():
        raise MissingPage(f"{name}: its page {f.name} is not installed with this trubal "
                          f"(looked in the package {PAGES_PACKAGE})")
    return f.read_text(encoding="utf-8")


def _isatty(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


def _write(out, text: str) -> None:
    """Write, with '?' for a character that the stream's encoding cannot hold (LANG=C)."""
    try:
        out.write(text)
    except UnicodeEncodeError:
        encoding = getattr(out, "encoding", None) or "ascii"
        out.write(text.encode(encoding, "replace").decode(encoding))


def render(page: str, console) -> str:
    """The Markdown ``page`` as ``console`` would print it."""
    from rich.markdown import Markdown
    with console.capture() as captured:
        console.print(Markdown(page))
    return captured.get()


def plain(page: str, width: int = 80, file=None) -> str:
    """The rendered page as plain text (no escape codes, no padding at line ends), in the
    characters that ``file``'s encoding can hold."""
    import io

    from rich.console import Console
    console = Console(file=file or io.StringIO(), force_terminal=False, highlight=False,
                      width=None if file else width)
    return "\n".join(line.rstrip() for line in render(page, console).splitlines())


def show(text: str, out=None, markdown: bool = True, pager: bool = True) -> None:
    """Print the list or a page to ``out``.  Not a terminal (pipe, file, test): plain text.
    A terminal: styled, and through the pager when the page is longer than the screen and
    ``pager`` allows it (a deck run by `trubal run` never stops in a pager)."""
    out = out or sys.stdout
    if not markdown:
        print(text, file=out)
        return
    if not _isatty(out):
        _write(out, plain(text, file=out) + "\n")     # as wide as $COLUMNS, else 80
        return
    from rich.console import Console
    console = Console(file=out, force_terminal=True, highlight=False)
    rendered = render(text, console)
    if pager and out is sys.stdout and rendered.count("\n") >= console.height - 1:
        import click
        out.flush()
        click.echo_via_pager(rendered.rstrip("\n"))
    else:
        _write(out, rendered)
        out.flush()
