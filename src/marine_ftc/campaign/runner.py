"""Running a campaign: :func:`run_campaign` checks it, prepares its directory, runs the pairs
not yet stored on an executor, stores each chunk as it completes and writes the report.
"""

from __future__ import annotations

import copy
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from marine_ftc.campaign.compare import (
    compared_markdown,
    summarize_compared,
    write_regression_scenarios,
)
from marine_ftc.campaign.executors import (
    MAX_CHUNK,
    DaskExecutor,
    Executor,
    PoolExecutor,
    SerialExecutor,
    _cpu_count,
    make_chunks,
)
from marine_ftc.campaign.paths import get_path
from marine_ftc.campaign.plan import CampaignPlan, campaign_spec
from marine_ftc.campaign.plots import write_plots
from marine_ftc.campaign.report import _json_value
from marine_ftc.campaign.spec import Campaign, check_controllers, resolve_base
from marine_ftc.campaign.store import RunStore
from marine_ftc.config.controllers import controller_entry
from marine_ftc.errors import ConfigError


@dataclass
class CampaignOutcome:
    """What a call of :func:`run_campaign` did."""

    out: Path
    total: int
    skipped: int
    computed: int = 0
    errors: int = 0
    interrupted: bool = False
    elapsed_s: float = 0.0
    loop_s: float = 0.0
    startup_s: float = float("nan")
    write_s: float = 0.0
    compute_s: float = 0.0
    workers: int = 1
    worker_names: set = field(default_factory=set)
    notes: list = field(default_factory=list)
    table: pd.DataFrame | None = None
    summary: dict | None = None


def _changed_keys(a, b, prefix: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in dict.fromkeys([*a, *b]):
            out += _changed_keys(a.get(k), b.get(k), f"{prefix}.{k}" if prefix else k)
        return out
    return [] if a == b else [prefix]


def _new_rows_on_the_stored_base(camp: Campaign, stored: dict, changed: list[str], base: dict,
                                 today: dict) -> list[str]:
    """A note per controller added on this resume whose own section has keys where the stored
    base differs from today's and that its ``set`` does not give: its new rows run the stored
    values (a variant is the stored base with its keys), not today's defaults."""
    notes = []
    for c in camp.controllers:
        if c.key in stored:
            continue
        try:
            section = f"controller.{controller_entry(c.name).section}."
        except ValueError:
            section = "controller."
        own = [k for k in changed if k.startswith(section)
               and not any(k == s or k.startswith(s + ".") for s in c.set)]
        if own:
            shown = ", ".join(f"{k} = {json.dumps(get_path(base, k))} (today {json.dumps(get_path(today, k))})"
                              for k in own[:3])
            more = f" and {len(own) - 3} more" if len(own) > 3 else ""
            notes.append(f"'{c.key}' is new here: its rows run the stored base's {shown}{more}, not "
                         f"today's; give these keys in its set to run today's values")
    return notes


def _completed_base(stored):
    """A stored base scenario with the keys added to the scenario since it was stored, at their
    defaults (what every run of it is validated to anyway): a variant may then set such a key
    on resume, and the key does not count as a change of the base."""
    if not isinstance(stored, dict):
        return stored
    try:
        full = resolve_base(stored)
    except ConfigError:
        return stored  # the plan's check reports it

    def fill(node: dict, ref: dict) -> dict:
        for k, v in ref.items():
            if k not in node:
                node[k] = v
            elif isinstance(node[k], dict) and isinstance(v, dict):
                fill(node[k], v)
        return node

    return fill(copy.deepcopy(stored), full)


def prepare_directory(
    camp: Campaign, out: Path, resume: bool
) -> tuple[RunStore, Campaign, list[str]]:
    """Create ``out``, or check it holds the same campaign (``--resume``).

    A resumed campaign keeps the base scenario stored in ``DIR/campaign.json``, so the runs it
    adds are made exactly like the first ones even if the built-in or file has changed since
    (a note says so).  Returns the store, the campaign to run and the notes."""
    store = RunStore(out)
    notes: list[str] = []
    if store.has_results() or store.campaign_file.exists():
        if not resume:
            raise ConfigError(
                "--out",
                f"{out} already holds a campaign; pass --resume to continue "
                "it, or choose another directory",
            )
        try:
            old = store.load_campaign()
        except Exception as exc:
            raise ConfigError("--resume", f"cannot read {store.campaign_file}: {exc}") from None
        base = _completed_base(old.base)
        changed: list[str] = []
        today = camp.base
        if base != camp.base:
            changed = _changed_keys(base, camp.base)
            more = ", ..." if len(changed) > 4 else ""
            notes.append(
                f"the base scenario has changed since this campaign started "
                f"({', '.join(changed[:4])}{more}); continuing with the stored one"
            )
            camp = camp.model_copy(update={"base": base})
            CampaignPlan(camp).check()  # the controllers' keys and draws on the stored base
        if old.identity() != camp.identity():
            diff = [
                k
                for k in ("seed", "fixed", "faults", "draws", "grid", "vary_noise_seed")
                if getattr(old, k) != getattr(camp, k)
            ]
            raise ConfigError(
                "--resume",
                f"{out} was made by a different campaign (differs in: "
                f"{', '.join(diff) or 'identity'}); only runs, controllers and "
                "survival_threshold may change on resume",
            )
        stored = {c.key: c for c in old.controllers}
        if changed:
            notes += _new_rows_on_the_stored_base(camp, stored, changed, base, today)
        made = ({k for _, k in store.done_keys()}
                if any(c.label and c.key not in stored for c in camp.controllers) else set())
        for j, c in enumerate(camp.controllers):
            if c.key in stored and stored[c.key] != c:
                raise ConfigError(
                    f"controllers[{j}]",
                    f"'{c.key}' is stored in {out} with another name, variant or set; its rows "
                    "there were made by that one (give this one another label)",
                )
            if c.label and c.key not in stored and c.key in made:
                # a label dropped on an earlier resume: what its rows were made with is unknown
                raise ConfigError(
                    f"controllers[{j}]",
                    f"'{c.key}' has rows in {out} but is not in its stored campaign, so the name, "
                    "variant and set they were made with are unknown (give this one another label)",
                )
    store.create()
    store.save_campaign(camp)
    return store, camp, notes


def run_campaign(
    camp: Campaign,
    out: str | Path,
    *,
    workers: int | None = None,
    scheduler=None,
    resume: bool = False,
    progress: bool = True,
    report: bool = True,
    on_chunk: Callable[[int, int], None] | None = None,
    max_chunk: int = MAX_CHUNK,
) -> CampaignOutcome:
    """Run every (run, controller) pair of ``camp`` not yet in ``out``; write the table and the
    report.  ``workers``: process-pool size (default: all cores; 0: in this process);
    ``scheduler``: a Dask address, ``Client`` or ``LocalCluster`` instead of the pool.
    ``on_chunk(done, total)`` is called after each chunk is stored.  Ctrl-C stops cleanly:
    finished runs are kept (consolidated into runs.parquet, no report: ``campaign compare``
    shows the partial table) and ``outcome.interrupted`` is set.

    The pool's workers start from a forkserver, which imports the caller's ``__main__``: a
    script calling this must guard its entry point with ``if __name__ == "__main__":``.
    """
    t_start = time.perf_counter()
    wall_start = time.time()
    check_controllers(camp)
    out = Path(out)
    store, camp, notes = prepare_directory(camp, out, resume)
    plan = CampaignPlan(camp)
    pairs = plan.pairs()
    done = store.done_keys()
    pending = [p for p in pairs if p not in done]
    outcome = CampaignOutcome(
        out=out, total=len(pairs), skipped=len(pairs) - len(pending), notes=notes
    )
    spec = campaign_spec(camp)
    executor: Executor | None = None
    if pending:
        if scheduler is not None:
            executor = DaskExecutor(spec, scheduler)
        elif workers == 0:
            executor = SerialExecutor(spec)
        else:
            executor = PoolExecutor(spec, min(workers or _cpu_count(), len(pending)))
        outcome.workers = executor.workers
        chunks = make_chunks(pending, executor.workers, max_chunk)
        bar = _progress(progress, len(pairs), outcome.skipped, camp.name)
        ready = []
        t_loop = time.perf_counter()
        try:
            with bar:
                for rows, info in executor.run(chunks):
                    t0 = time.perf_counter()
                    store.append(rows)
                    outcome.write_s += time.perf_counter() - t0
                    outcome.computed += len(rows)
                    outcome.errors += sum(1 for r in rows if r.get("error"))
                    outcome.compute_s += sum(r["worker_time_s"] for r in rows)
                    if info.get("worker") not in outcome.worker_names:
                        outcome.worker_names.add(info.get("worker"))
                        if info.get("ready_at"):
                            ready.append(info["ready_at"])
                    bar.advance(len(rows))
                    if on_chunk is not None:
                        on_chunk(outcome.skipped + outcome.computed, len(pairs))
        except KeyboardInterrupt:
            outcome.interrupted = True
            executor.stop()
        except BaseException:
            executor.stop()
            raise
        finally:
            if isinstance(executor, DaskExecutor) and not outcome.interrupted:
                executor.close()
        outcome.loop_s = time.perf_counter() - t_loop
        if ready:
            outcome.startup_s = max(ready) - wall_start
    outcome.table = store.consolidate()
    if report and len(outcome.table) and not outcome.interrupted:
        outcome.summary = write_report(
            out, outcome.table, camp, complete=outcome.skipped + outcome.computed >= len(pairs)
        )
    outcome.elapsed_s = time.perf_counter() - t_start
    return outcome


class _NoBar:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def advance(self, n: int) -> None:
        pass


class _Bar:
    """A rich progress bar on stderr: runs done / total, rate, elapsed, ETA.

    Rate and ETA count the runs finished by this session since it started (start-up
    included), which is steadier than rich's windowed estimate when chunks arrive in bursts."""

    def __init__(self, total: int, completed: int, name: str):
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            ProgressColumn,
            TextColumn,
            TimeElapsedColumn,
        )
        from rich.text import Text

        start, initial = time.monotonic(), completed

        def rate(task) -> float:
            dt = time.monotonic() - start
            return (task.completed - initial) / dt if dt > 0 else 0.0

        class Rate(ProgressColumn):
            def render(self, task):
                r = rate(task)
                return Text(f"{r:.1f} runs/s" if r > 0 else "- runs/s")

        class Eta(ProgressColumn):
            def render(self, task):
                r = rate(task)
                if r <= 0:
                    return Text("eta -:--:--")
                sec = round((task.total - task.completed) / r)
                return Text(f"eta {sec // 3600}:{sec // 60 % 60:02d}:{sec % 60:02d}")

        self.progress = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            Rate(),
            TimeElapsedColumn(),
            Eta(),
            console=Console(stderr=True),
            transient=False,
        )
        self.task = self.progress.add_task(name, total=total, completed=completed)

    def __enter__(self):
        self.progress.start()
        return self

    def __exit__(self, *exc):
        self.progress.stop()
        return False

    def advance(self, n: int) -> None:
        self.progress.advance(self.task, n)


def _progress(enabled: bool, total: int, completed: int, name: str):
    return _Bar(total, completed, name) if enabled else _NoBar()


def write_summary(out: str | Path, summary: dict) -> None:
    """DIR/summary.json and DIR/summary.md of a compared summary."""
    out = Path(out)
    (out / "summary.json").write_text(
        json.dumps(summary, indent=2, allow_nan=False, default=_json_value)
    )
    (out / "summary.md").write_text(compared_markdown(summary))


def write_report(
    out: str | Path,
    df: pd.DataFrame,
    camp: Campaign,
    complete: bool = True,
    reference: str | None = None,
    plots: bool = True,
) -> dict:
    """DIR/summary.json, DIR/summary.md (with the comparison against ``reference``, default
    the first controller, and the regressions' scenarios in DIR/regressions/) and the plots;
    returns the summary."""
    out = Path(out)
    summary = summarize_compared(df, camp, complete=complete, reference=reference)
    write_regression_scenarios(out, camp, summary["regressions"])
    write_summary(out, summary)
    if plots:
        write_plots(out, df, camp)
    return summary
