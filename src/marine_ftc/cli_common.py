"""What every ``marine-ftc`` command shares: turning a tool error into its lines and exit code."""

from __future__ import annotations

import typer

from marine_ftc.errors import MarineFTCError


def fail(exc: MarineFTCError) -> None:
    """Print one ``error:`` line per problem of ``exc`` and exit with its code (never a traceback)."""
    for line in exc.lines:
        typer.echo(f"error: {line}", err=True)
    raise typer.Exit(exc.exit_code)
