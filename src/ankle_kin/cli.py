"""The command line: the only module that imports typer. Heavy modules are imported inside commands
so that ``ankle-kin --help`` stays fast."""

from __future__ import annotations

import sys
from enum import Enum
from pathlib import Path
from typing import Optional

import typer

app = typer.Typer(
    name="ankle-kin",
    help="Alignment-free joint angles about anatomical axes from optical motion capture (Pontius & Kim 2021).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


class TableFormat(str, Enum):
    csv = "csv"
    parquet = "parquet"


def _fail(message: str) -> None:
    typer.echo(f"Error: {' '.join(str(message).split())}", err=True)
    raise typer.Exit(code=1)


def _version(value: bool) -> None:
    if value:
        from . import __version__

        typer.echo(f"ankle-kin {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True, help="Print the version and exit."),
) -> None:
    """Alignment-free joint angles about anatomical axes from optical motion capture."""


@app.command()
def process(
    session: Path = typer.Argument(..., help="Session YAML file (see configs/example_session.yaml)."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="Output folder; default: the session's `output` key."),
    fmt: TableFormat = typer.Option(TableFormat.csv, "--format", "-f", help="Table format."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="Print nothing but errors and warnings."),
) -> None:
    """Compute per-frame net joint angles in the virtual frame V for every trial of a session.

    Writes OUT/<trial>.csv (or .parquet) per trial and OUT/run.json, all or nothing.
    """
    import warnings

    from .errors import AnkleKinError, AnkleKinWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", AnkleKinWarning)
        try:
            from .pipeline import process as run

            result = run(session, out, fmt.value)
        except AnkleKinError as err:
            for w in caught:
                if issubclass(w.category, AnkleKinWarning):
                    typer.echo(f"Warning: {w.message}", err=True)
            _fail(str(err))
    for w in caught:
        if issubclass(w.category, AnkleKinWarning):
            typer.echo(f"Warning: {w.message}", err=True)
    if not quiet:
        for t in result.record["trials"]:
            typer.echo(f"{t['trial']}: {t['valid_frames']}/{t['frames']} frames valid")
        folder = result.written[0].parent if result.written else out
        typer.echo(f"wrote {len(result.written)} files to {folder}")


def main() -> None:
    """Console-script entry point."""
    app()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
