"""``marine-ftc benchmark``: the versioned controller suite (see ``docs/benchmark.md``)."""

from __future__ import annotations

import signal
from pathlib import Path
from typing import Annotated

import typer

from marine_ftc.cli_common import ProgressOption, WorkersOption, fail
from marine_ftc.errors import MarineFTCError


def _sigterm_as_interrupt(signum, frame):
    raise KeyboardInterrupt


def _resumable(job, out: Path):
    """Run a resumable study (``job()`` -> an outcome with ``notes`` and ``interrupted``):
    SIGTERM stops it like Ctrl-C, bad input exits 2, an interruption 130 (finished runs kept)."""
    old = signal.signal(signal.SIGTERM, _sigterm_as_interrupt)
    try:
        res = job()
    except MarineFTCError as exc:
        fail(exc)
    except OSError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(1) from None
    finally:
        signal.signal(signal.SIGTERM, old)
    for note in res.notes:
        typer.echo(f"note: {note}", err=True)
    if res.interrupted:
        typer.echo(f"interrupted: finished runs are kept in {out}; rerun the same command to "
                   "continue", err=True)
        raise typer.Exit(130)
    return res


def benchmark_cmd(
    controllers: Annotated[
        list[str] | None,
        typer.Argument(
            help="controllers to score (`marine-ftc controllers`; name or name:variant); "
            "pefc and aofc are always added as references",
            show_default=False,
        ),
    ] = None,
    out: Annotated[Path, typer.Option(help="output directory")] = Path("out/benchmark"),
    draws: Annotated[int, typer.Option(help="draws of the random-fault campaign")] = 50,
    workers: WorkersOption = None,
    progress: ProgressOption = True,
) -> None:
    """Score controllers on the fixed, versioned suite (paper, paper-slow-contact, the
    random-fault campaign): DIR/scorecard.md and DIR/scorecard.json. Resumable: rerun the same
    command to finish an interrupted suite (only missing runs are computed)."""
    from marine_ftc.benchmark import SUITE_VERSION, run_benchmark

    typer.echo(f"benchmark suite {SUITE_VERSION}: {draws} random-fault draws -> {out}", err=True)
    res = _resumable(lambda: run_benchmark(list(controllers or []), out, draws=draws,
                                           workers=workers, progress=progress), out)
    typer.echo((out / "scorecard.md").read_text())
    computed = sum(res.computed.values())
    skipped = sum(res.skipped.values())
    typer.echo(f"{computed} runs computed, {skipped} already there, {res.bounds_computed} lower "
               f"bounds computed; wrote {out / 'scorecard.md'}, {out / 'scorecard.json'}, "
               f"{out / 'report.html'}",
               err=True)


def realism_cmd(
    controllers: Annotated[
        list[str] | None,
        typer.Argument(help="controllers to study (default: pefc pfc aofc pefc-fa baseline)",
                       show_default=False),
    ] = None,
    base: Annotated[str, typer.Option(help="scenario: built-in name or TOML file")] = "paper",
    seeds: Annotated[int, typer.Option(help="noise seeds (and model draws) per condition")] = 20,
    conditions: Annotated[
        str | None,
        typer.Option(help="comma-separated subset of perfect,model,sensors,thrusters,all, "
                     "or sensors-ekf (plain EKF), thrusters-repaired, all-repaired (the "
                     "thruster-lag repair); perfect is always run", show_default=False),
    ] = None,
    out: Annotated[Path, typer.Option(help="output directory")] = Path("out/realism"),
    workers: WorkersOption = None,
    progress: ProgressOption = True,
) -> None:
    """How much of each controller's performance survives imperfect information: the scenario
    under model error, sensors + EKF, thruster lag and rate limit, and all at once, each beside
    perfect information (docs/realism.md). Writes DIR/realism.md and DIR/realism.json; every
    condition is a resumable campaign in DIR/<condition>/."""
    from marine_ftc.realism import run_study

    conds = [c.strip() for c in conditions.split(",") if c.strip()] if conditions else None
    res = _resumable(lambda: run_study(list(controllers or []) or None, out, base=base,
                                       seeds=seeds, conditions=conds, workers=workers,
                                       progress=progress), out)
    typer.echo((out / "realism.md").read_text())
    typer.echo(f"{res.computed} runs computed, {res.skipped} already there; wrote "
               f"{out / 'realism.md'}, {out / 'realism.json'}", err=True)
