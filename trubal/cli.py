"""The `trubal` command line."""
from __future__ import annotations

import os
import sys

import click

from . import __version__


@click.group(invoke_without_command=True)
@click.version_option(__version__, prog_name="trubal")
@click.pass_context
def main(ctx):
    """trubal: DEM of spheres in a periodic cell, driven by TRUBAL 1.51 commands.

    With no subcommand, opens the interactive session (history in ~/.trubal_history or
    $TRUBAL_HISTORY, Tab completion, Ctrl-C stops a long cycle); with standard input not a
    terminal it reads the lines plainly.

    Results go to stdout, messages to stderr.  Exit status: 0 done; 1 an error that a
    subcommand reports (a history that cannot be plotted ...); 2 a bad deck line, a failed
    line of a piped session, or bad command-line usage; 3 the run became unstable; 130
    interrupted."""
    if ctx.invoked_subcommand is None:
        from .repl import run_repl
        sys.exit(run_repl())


@main.command()
@click.argument("decks", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("--strict", is_flag=True, help="Treat a line that is no command as an error.")
@click.option("--quiet", "-q", is_flag=True,
              help="Print only warnings and errors (no results, notes or progress).")
@click.option("--history-every", type=click.IntRange(min=1), default=50, show_default=True,
              help="Cycles between regular history rows (1 or more).")
@click.option("--output-dir", type=click.Path(file_okay=False), default=".",
              help="Folder for histories, snapshots and TRUBAL.OUT (default: here).")
@click.option("--set", "assignments", multiple=True, metavar="NAME=VALUE",
              help="Give a deck parameter ($NAME or ${NAME} in the deck); repeatable.")
@click.option("--vtk-every", type=click.IntRange(min=0), default=0, metavar="N",
              help="Write a VTK series <deck>.pvd (spheres, contacts, cell) every N cycles "
                   "into the output folder, for ParaView (0: none).")
def run(decks, strict, quiet, history_every, output_dir, assignments, vtk_every):
    """Run decks in order, as separate TRUBAL runs in one folder.

    On a terminal a Cycle longer than a second shows a progress bar (on stderr; not with
    --quiet); without a terminal nothing extra is printed.

    Exit status: 0 done, 2 an error in a deck or in writing its files (a full disk, a folder
    that cannot be written, a file another run is writing), 3 the run became unstable, 130
    interrupted."""
    from .batch import run_deck
    from .progress import CycleProgress
    from .session import Options
    try:
        os.makedirs(output_dir, exist_ok=True)
    except OSError as e:
        click.echo(f"error: cannot create the output folder {output_dir}: {e.strerror}\n"
                   f"  suggestion: give --output-dir a folder that can be written", err=True)
        sys.exit(2)
    opts = Options(history_every=history_every, workdir=output_dir, vtk_every=vtk_every,
                   quiet=quiet)
    out = open(os.devnull, "w") if quiet else sys.stdout
    progress = None if quiet else CycleProgress()
    progress = progress if progress is not None and progress.enabled else None
    from .language.parameters import check_decks, parse_assignments
    try:
        values = parse_assignments(assignments)
        check_decks(decks, values)
    except ValueError as e:
        click.echo(f"error: {e}", err=True)
        sys.exit(2)
    for deck in decks:
        code = run_deck(deck, strict=strict, options=opts, out=out, parameters=values,
                        progress=progress)
        if code:
            sys.exit(code)


@main.command("help")
@click.argument("word", required=False, default="")
def help_cmd(word):
    """Show the command list, or the page of one command (on a terminal, a page longer than
    the screen goes through the pager: $PAGER, or less).

    Exit status: 0 shown, 1 the page is not installed, 2 the word is no command or is
    ambiguous."""
    from .help import MissingPage, help_text, show
    from .language.syntax import InputError
    try:
        text = help_text(word)
    except InputError as e:
        click.echo(e.format(), err=True)
        sys.exit(2)
    except MissingPage as e:
        click.echo(f"error: {e}", err=True)
        sys.exit(1)
    show(text, sys.stdout, markdown=bool(word))


def _register():
    from .lubrication.calculator import lub_command
    from .plot import plot_command
    main.add_command(lub_command, "lub")
    main.add_command(plot_command, "plot")
    from .sweep import sweep_command
    main.add_command(sweep_command, "sweep")
    from .critical import critical_command
    main.add_command(critical_command, "critical")
    from .rheology import rheology_command
    main.add_command(rheology_command, "rheology")


_register()

if __name__ == "__main__":
    main()
