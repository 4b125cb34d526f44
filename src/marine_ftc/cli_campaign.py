"""``marine-ftc campaign``: Monte Carlo and sweeps over a scenario (see ``docs/campaigns.md``).

``marine-ftc campaign FILE.toml`` is short for ``marine-ftc campaign run FILE.toml``;
``campaign example``, ``campaign compare DIR [DIR ...]`` and ``campaign draw FILE RUN`` are the other
commands.  Exit codes as for the rest of the tool: 2 an invalid campaign file or option, 1 runs
could not be executed, 130 interrupted (finished runs are kept; continue with ``--resume``).
"""

from __future__ import annotations

import signal
import tomllib
from pathlib import Path
from typing import Annotated

import typer
from typer.core import TyperGroup

from marine_ftc.cli_common import ProgressOption, WorkersOption, fail
from marine_ftc.errors import MarineFTCError


class _DefaultRunGroup(TyperGroup):
    """A group whose first argument, if it is not a subcommand, is the FILE of ``run``."""

    def parse_args(self, ctx, args):
        if args and args[0] not in self.commands and args[0] not in ("--help", "-h"):
            args = ["run", *args]
        return super().parse_args(ctx, args)


campaign_app = typer.Typer(
    cls=_DefaultRunGroup,
    no_args_is_help=True,
    add_completion=False,
    help="Monte Carlo campaigns and parameter sweeps: `campaign FILE.toml [--out DIR] "
    "[--workers N] [--scheduler ADDRESS] [--resume] [--runs N]`, `campaign example`, "
    "`campaign compare DIR [DIR ...] [--reference C]`, `campaign draw FILE RUN [--controller C]`; examples: "
    "`campaign example` (paper-monte-carlo), "
    "`campaign example random-faults`.",
)


def _sigterm_as_interrupt(signum, frame):
    raise KeyboardInterrupt


@campaign_app.command("run")
def run_cmd(
    file: Annotated[Path, typer.Argument(help="campaign TOML (see `marine-ftc campaign example`)")],
    out: Annotated[
        Path | None, typer.Option(help="output directory (default: out/<campaign name>)")
    ] = None,
    workers: WorkersOption = None,
    scheduler: Annotated[
        str | None, typer.Option(help="Dask scheduler address, e.g. tcp://host:8786")
    ] = None,
    resume: Annotated[
        bool,
        typer.Option("--resume", help="continue a campaign in DIR, skipping its finished runs"),
    ] = False,
    runs: Annotated[
        int | None, typer.Option(help="override the number of Monte Carlo draws")
    ] = None,
    progress: ProgressOption = True,
) -> None:
    """Run a campaign: DIR/runs.parquet (one row per run and controller), DIR/summary.json,
    DIR/summary.md and plots."""
    from marine_ftc.campaign import compare_table, console, load_campaign, run_campaign

    if workers is not None and workers < 0:
        typer.echo("error: --workers: must be >= 0", err=True)
        raise typer.Exit(2)
    if workers is not None and scheduler is not None:
        typer.echo(
            "error: --workers: not used with --scheduler (the cluster has its workers)", err=True
        )
        raise typer.Exit(2)
    old = signal.signal(signal.SIGTERM, _sigterm_as_interrupt)
    try:
        camp = load_campaign(file, runs=runs)
        out = out or Path("out") / camp.name
        where = scheduler or (
            f"{workers} local workers"
            if workers
            else "this process"
            if workers == 0
            else "all local cores"
        )
        typer.echo(
            f"campaign '{camp.name}': {camp.n_runs} runs x {len(camp.controllers)} "
            f"controllers on {where} -> {out}",
            err=True,
        )
        res = run_campaign(
            camp, out, workers=workers, scheduler=scheduler, resume=resume, progress=progress
        )
    except MarineFTCError as exc:
        fail(exc)
    except OSError as exc:  # e.g. DIR not writable
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(1) from None
    finally:
        signal.signal(signal.SIGTERM, old)
    done = res.skipped + res.computed
    for note in res.notes:
        typer.echo(f"note: {note}", err=True)
    if res.summary is not None:
        console().print(compare_table(res.summary))
    typer.echo(
        f"{res.computed} runs computed, {res.skipped} already there, {done}/{res.total} "
        f"finished in {res.elapsed_s:.1f} s; wrote {out / 'runs.parquet'}"
        + (f", {out / 'summary.md'}" if res.summary is not None else ""),
        err=True,
    )
    if res.errors:
        typer.echo(
            f"warning: {res.errors} runs could not be built or run (see the 'error' column)",
            err=True,
        )
    if res.interrupted:
        typer.echo(
            f"interrupted: {done}/{res.total} runs finished and kept in {out / 'runs.parquet'} "
            f"(`marine-ftc campaign compare {out}` shows them); continue with "
            f"`marine-ftc campaign {file} --out {out} --resume`",
            err=True,
        )
        raise typer.Exit(130)


@campaign_app.command("example")
def example_cmd(
    name: Annotated[
        str,
        typer.Argument(
            help="which example: paper-monte-carlo (the default: Monte Carlo over the paper's "
            "faults, PEFC/PFC/AOFC), random-faults (1-3 random faults per draw, each row "
            "with its feasibility class: the campaign of `marine-ftc benchmark`), "
            "bluerov2-faults (random-faults carried to the BlueROV2 Heavy) or pefc-fa-ablation "
            "(PEFC-FA with each of its parts off in turn, on random-faults' draws)"
        ),
    ] = "paper-monte-carlo",
) -> None:
    """Print a commented example campaign: `campaign example` (paper-monte-carlo),
    `campaign example random-faults`, `campaign example bluerov2-faults` or
    `campaign example pefc-fa-ablation`."""
    from marine_ftc.campaign import EXAMPLES
    from marine_ftc.errors import ConfigError

    if name not in EXAMPLES:
        fail(ConfigError("NAME", f"no example '{name}' (examples: {', '.join(EXAMPLES)})"))
    typer.echo(EXAMPLES[name], nl=False)


@campaign_app.command("compare")
def compare_cmd(
    directories: Annotated[
        list[Path],
        typer.Argument(help="a campaign's output directory; several are compared as one pool",
                       metavar="DIR"),
    ],
    reference: Annotated[
        str | None,
        typer.Option(help="controller the others are paired against (default: the first)"),
    ] = None,
    against: Annotated[
        str | None,
        typer.Option(help="count, per controller and class, the runs it loses that this "
                     "controller holds and the runs it holds that this one loses (an ablation "
                     "read against the full controller)"),
    ] = None,
    recheck: Annotated[
        int,
        typer.Option(min=0, help="run every regression again N times per controller it names, the "
                     "initial pose moved by 1 mm / 0.1 mrad, and say whether it is robust or "
                     "marginal (0: no re-check)"),
    ] = 0,
    out: Annotated[
        Path | None,
        typer.Option(help="also write the comparison (of all the directories) to this Markdown "
                     "file, and its figures as JSON beside it (same name, .json)"),
    ] = None,
    workers: WorkersOption = None,
) -> None:
    """Print the per-controller table, survival per feasibility class, paired medians against
    the reference controller (each with its 95 % interval) and the regressions (runs one
    controller loses while another holds, each with the command that reproduces it) of a
    campaign directory (finished or not); writes the regressions' scenarios to DIR/regressions/.
    Several directories (e.g. the same campaign on several seeds) are compared as one pool:
    survival and paired medians over all their runs, every regression named by its campaign,
    and a row of figures per campaign. With --recheck N, each regression is run again N times
    with its initial pose moved slightly (docs/campaigns.md), and the summary says how many
    copies each controller holds."""
    import json

    from marine_ftc.campaign import console
    from marine_ftc.campaign.compare import compare_pooled, comparison_tables, pooled_markdown
    from marine_ftc.campaign.report import _json_value
    from marine_ftc.errors import ConfigError

    try:
        if out is not None and out.suffix != ".md":
            raise ConfigError("--out", f"{out}: give a Markdown file name (ending in .md)")
        seen: dict[Path, Path] = {}
        for d in directories:  # one directory twice (also as out/a and out/a/) would count twice
            if d.resolve() in seen:
                raise ConfigError("DIRECTORY", f"{d} is the directory {seen[d.resolve()]} again")
            seen[d.resolve()] = d
        parts = [_compare_one(d, reference, against, recheck, workers) for d in directories]
        summary = parts[0]["summary"]
        if len(parts) > 1 or out is not None:
            pooled = compare_pooled(parts, reference, against)
        if out is not None:
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(pooled_markdown(pooled))
            out.with_suffix(".json").write_text(
                json.dumps(pooled, indent=2, allow_nan=False, default=_json_value))
    except MarineFTCError as exc:
        fail(exc)
    con = console()
    for table in comparison_tables(summary if len(parts) == 1 else pooled):
        con.print(table)
    for p in parts:
        typer.echo(f"{p['rows']}/{p['expected']} runs in {p['dir'] / 'runs.parquet'}")
    if out is not None:
        typer.echo(f"wrote {out} and {out.with_suffix('.json')}")


def _compare_one(directory: Path, reference, against, recheck: int, workers) -> dict:
    """One directory's comparison, as ``campaign compare DIR`` makes it (the regressions'
    scenarios written, re-checked if asked, the summary written when it has more than the
    report's): the part :func:`~marine_ftc.campaign.compare.compare_pooled` pools."""
    from marine_ftc.campaign import RunStore
    from marine_ftc.campaign.compare import summarize_compared, write_regression_scenarios
    from marine_ftc.campaign.executors import _cpu_count
    from marine_ftc.campaign.recheck import recheck_regressions
    from marine_ftc.campaign.runner import write_summary
    from marine_ftc.errors import ConfigError

    store = RunStore(directory)
    camp = store.load_campaign()
    if not store.has_results():
        raise ConfigError(str(directory), "no finished runs yet")
    df = store.consolidate()
    n_expected = camp.n_runs * len(camp.controllers)
    summary = summarize_compared(
        df, camp, complete=len(df) >= n_expected, reference=reference, against=against
    )
    write_regression_scenarios(directory, camp, summary["regressions"])
    if recheck:
        recheck_regressions(camp, summary["regressions"], recheck,
                            workers=_cpu_count() if workers is None else workers)
    if recheck or against:
        write_summary(directory, summary)
    keys = [c.key for c in camp.controllers]
    sel = df[df["controller"].isin(keys) & (df["run"] < camp.n_runs)] if len(df) else df
    return {"name": str(directory), "dir": directory, "df": sel, "campaign": camp,
            "summary": summary, "rows": len(df), "expected": n_expected}


@campaign_app.command("draw")
def draw_cmd(
    file: Annotated[Path, typer.Argument(help="campaign TOML (see `marine-ftc campaign example`)")],
    run: Annotated[int, typer.Argument(help="run index, 0 to the campaign's runs - 1 (x its grid points)")],
    controller: Annotated[
        str | None,
        typer.Option(help="controller label (default: the first); a variant's scenario carries its keys"),
    ] = None,
    out: Annotated[
        Path | None, typer.Option(help="write the scenario TOML to this file (default: print it)")
    ] = None,
    set_: Annotated[
        list[str] | None,
        typer.Option("--set", help="KEY=VALUE (repeatable): a dotted scenario key and a TOML value, "
                     "e.g. controller.pefc_fa.fault_aware.fallback_aofc_escape=1.5, set on top"),
    ] = None,
) -> None:
    """Print the scenario of one run of a campaign for one controller, as the campaign draws it
    (faults, current, noise seed and the controller's keys), without running the campaign:
    `marine-ftc run` on it redoes that row. `--set KEY=VALUE` (or an edit of the file) tries a
    change on that draw."""
    from marine_ftc.campaign import load_campaign
    from marine_ftc.campaign.compare import run_command, run_scenario
    from marine_ftc.errors import ConfigError
    from marine_ftc.scenario import to_toml

    try:
        camp = load_campaign(file)
        if not 0 <= run < camp.n_runs:
            raise ConfigError("RUN", f"must be 0 to {camp.n_runs - 1}, the campaign's runs (got {run})")
        labels = [c.key for c in camp.controllers]
        label = labels[0] if controller is None else controller
        if label not in labels:
            raise ConfigError("--controller", f"no controller '{label}' in the campaign "
                                              f"(its controllers: {', '.join(labels)})")
        keys = {}
        for item in set_ or []:
            key, sep, raw = item.partition("=")
            if not sep or not key.strip():
                raise ConfigError("--set", f"must be KEY=VALUE (got {item!r})")
            try:
                keys[key.strip()] = tomllib.loads(f"v = {raw.strip()}")["v"]
            except tomllib.TOMLDecodeError:
                raise ConfigError("--set", f"{key.strip()}: the value must be a TOML value, e.g. 1.5, "
                                           f"true, [0.1, 0.3] or \"pefc\" (got {raw!r})") from None
        text = to_toml(run_scenario(camp, run, label, keys=keys))
    except MarineFTCError as exc:
        fail(exc)
    if out is None:
        typer.echo(text, nl=False)
        return
    try:
        out.write_text(text)
    except OSError as exc:
        typer.echo(f"error: --out: {exc}", err=True)
        raise typer.Exit(2) from None
    how = "runs it with the keys set" if keys else "redoes it"
    typer.echo(f"wrote {out} (run {run} of campaign '{camp.name}', controller '{label}'; "
               f"`{run_command(out, camp, label)}` {how})", err=True)
