"""What every ``marine-ftc`` command shares: turning a tool error into its lines and exit code."""

from __future__ import annotations

import atexit
import os
import sys
import threading
from typing import Annotated

import typer

from marine_ftc.errors import MarineFTCError

#: the options every command that runs a campaign takes (campaign, benchmark, realism)
WorkersOption = Annotated[
    int | None, typer.Option(help="local worker processes (default: all cores; 0: in this process)")]
ProgressOption = Annotated[bool, typer.Option(help="show a progress bar")]


def fail(exc: MarineFTCError) -> None:
    """Print one ``error:`` line per problem of ``exc`` and exit with its code (never a traceback)."""
    for line in exc.lines:
        typer.echo(f"error: {line}", err=True)
    raise typer.Exit(exc.exit_code)


def exit_now(code) -> None:
    """End the process with ``code`` (a ``SystemExit`` code) without the interpreter's
    finalization.

    Tearing down the modules a command loads (numba and llvmlite, xarray, matplotlib) took
    ~0.35 s of every ``marine-ftc run``, after its work was done and its files closed.  What a
    normal exit does that matters still happens: the ``atexit`` handlers run (logging,
    multiprocessing) and stdout/stderr are flushed.  While any non-daemon thread is alive the
    exit is the normal one, which waits for it."""
    if isinstance(code, str):  # as Python does: the message on stderr, status 1
        print(code, file=sys.stderr)
        code = 1
    code = 0 if code is None else int(code)
    if any(t.is_alive() and not t.daemon for t in threading.enumerate() if t is not threading.main_thread()):
        sys.exit(code)
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe: nothing more can be said
            code = code or 1
    os._exit(code)
