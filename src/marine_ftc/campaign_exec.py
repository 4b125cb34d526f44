"""Running a campaign: a local process pool or a Dask cluster, results kept as runs finish.

Storage (:class:`RunStore`), in the output directory ``DIR``:

- ``DIR/campaign.json``: the campaign, base scenario resolved (what ``--resume`` checks);
- ``DIR/runs/part-*.parquet``: one small file per finished chunk of runs, written to a temporary
  name, flushed to disk and renamed (``os.replace`` is atomic), so a SIGKILL at any instant
  leaves either the whole chunk or nothing;
- ``DIR/runs.parquet``: the consolidated table (parts merged at the end of a campaign and by
  ``campaign compare``; the parts are deleted only after it is safely on disk).

The table is always read as runs.parquet plus every part, duplicates of a (run, controller)
pair dropped, so no interruption can lose or duplicate a finished run.

Execution: the main process submits chunks of (run, controller) pairs -- compact specs, the
campaign itself goes to each worker once -- and writes each chunk's rows as it completes.
Chunks shrink as the campaign nears its end (guided scheduling) to keep workers busy.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import signal
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from marine_ftc.campaign import Campaign, CampaignPlan, campaign_spec, check_controllers, run_pairs
from marine_ftc.errors import CampaignError, ConfigError

KEY = ["run", "controller"]
#: columns that vary from one execution to the next (excluded when comparing tables)
TIMING_COLUMNS = ("wall_time_s", "worker_time_s", "worker_cpu_s")
MAX_CHUNK = 16


# ----------------------------------------------------------------------------- storage


def _fsync_dir(path: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _atomic_parquet(data: pd.DataFrame | list[dict], path: Path) -> None:
    """Write ``data`` to ``path`` so that the file is either absent or complete and on disk."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")
    if isinstance(data, list):
        # every key of every row (an error row has no metric columns; from_pylist would take
        # the first row's keys only)
        columns = list(dict.fromkeys(k for row in data for k in row))
        try:  # pyarrow directly: ~5x faster than pandas for a few rows
            table = pa.table({c: [row.get(c) for row in data] for c in columns})
        except (pa.ArrowInvalid, pa.ArrowTypeError):  # e.g. a `choice` draw mixing types
            table = pa.Table.from_pandas(
                pd.DataFrame(data).astype({"controller": str}), preserve_index=False
            )
    else:
        table = pa.Table.from_pandas(data, preserve_index=False)
    pq.write_table(table, tmp)
    with open(tmp, "rb+") as f:
        os.fsync(f.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


def _atomic_text(text: str, path: Path) -> None:
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


def normalize_table(df: pd.DataFrame) -> pd.DataFrame:
    """Sorted by (run, controller), one row per pair, stable dtypes."""
    if df.empty:
        return df
    df = df.drop_duplicates(subset=KEY, keep="first")
    for col in ("diverged",):
        if col in df:
            df[col] = df[col].fillna(False).astype(bool)
    for col in ("error", "divergence_signal"):
        if col in df:
            df[col] = df[col].fillna("").astype(str)
    return df.sort_values(KEY, kind="stable").reset_index(drop=True)


class RunStore:
    """The rows of a campaign directory (see the module docstring)."""

    def __init__(self, out: str | Path):
        self.out = Path(out)
        self.parts = self.out / "runs"
        self.table = self.out / "runs.parquet"
        self.campaign_file = self.out / "campaign.json"

    def create(self) -> None:
        """Make the directories; remove temporary files a killed writer left (``.*.tmp``).

        Only the campaign process writes, so at its start no temporary file is in flight."""
        self.parts.mkdir(parents=True, exist_ok=True)
        for d in (self.out, self.parts):
            for tmp in d.glob(".*.tmp"):
                tmp.unlink(missing_ok=True)

    def append(self, rows: list[dict]) -> Path:
        """Durably add rows (one chunk) as a new part file."""
        path = self.parts / f"part-{time.time_ns():020d}-{uuid.uuid4().hex[:8]}.parquet"
        _atomic_parquet(rows, path)
        return path

    def _part_files(self) -> list[Path]:
        return sorted(self.parts.glob("part-*.parquet")) if self.parts.is_dir() else []

    def read(self) -> pd.DataFrame:
        frames = []
        if self.table.exists():
            frames.append(pd.read_parquet(self.table))
        frames += [pd.read_parquet(p) for p in self._part_files()]
        frames = [f for f in frames if not f.empty]
        if not frames:
            return pd.DataFrame(columns=KEY)
        return normalize_table(pd.concat(frames, ignore_index=True, sort=False))

    def done_keys(self) -> set[tuple[int, str]]:
        df = self.read()
        return (
            set(zip(df["run"].astype(int), df["controller"].astype(str), strict=True))
            if len(df)
            else set()
        )

    def consolidate(self) -> pd.DataFrame:
        """Merge the parts into runs.parquet (atomically), then delete the merged parts."""
        parts = self._part_files()
        df = self.read()
        if parts or not self.table.exists():
            if len(df):
                _atomic_parquet(df, self.table)
            for p in parts:
                p.unlink(missing_ok=True)
        return df

    def has_results(self) -> bool:
        return self.table.exists() or bool(self._part_files())

    def load_campaign(self) -> Campaign:
        if not self.campaign_file.exists():
            raise ConfigError(str(self.out), "not a campaign directory (no campaign.json)")
        return Campaign.model_validate_json(self.campaign_file.read_text())

    def save_campaign(self, camp: Campaign) -> None:
        _atomic_text(json.dumps(json.loads(campaign_spec(camp)), indent=1), self.campaign_file)


# ----------------------------------------------------------------------------- chunks


def make_chunks(pairs: list, workers: int, max_chunk: int = MAX_CHUNK) -> list[list]:
    """Guided self-scheduling: chunk size = remaining / (4 workers), within [1, max_chunk]."""
    chunks, i = [], 0
    while i < len(pairs):
        size = max(1, min(max_chunk, math.ceil((len(pairs) - i) / (4 * max(workers, 1)))))
        chunks.append(pairs[i : i + size])
        i += size
    return chunks


# ----------------------------------------------------------------------------- executors

_POOL_SPEC: dict = {}


def _pool_init(spec: str, main_pid: int) -> None:
    """Process-pool worker start: ignore Ctrl-C (the main process stops the pool), load the
    campaign and the compiled kernels, and exit if the main process disappears."""
    from marine_ftc.campaign import plan_from_spec, warm_up

    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watchdog():
        while True:
            time.sleep(1.0)
            try:
                os.kill(main_pid, 0)
            except ProcessLookupError:
                os._exit(1)

    threading.Thread(target=watchdog, daemon=True).start()
    _POOL_SPEC["spec"] = spec
    plan_from_spec(spec)
    warm_up(spec)


def _pool_task(pairs):
    return run_pairs(_POOL_SPEC["spec"], pairs)


class Executor:
    """Runs chunks; yields (rows, info) as they complete. ``stop()`` cancels what is left."""

    workers: int = 1

    def run(self, chunks: list[list]) -> Iterator[tuple[list[dict], dict]]:
        raise NotImplementedError

    def stop(self) -> None:
        pass


class SerialExecutor(Executor):
    """In the calling process (``--workers 0``): for debugging and tiny campaigns."""

    def __init__(self, spec: str):
        self.spec = spec

    def run(self, chunks):
        for ch in chunks:
            yield run_pairs(self.spec, ch)


class PoolExecutor(Executor):
    """A local :class:`concurrent.futures.ProcessPoolExecutor` (forkserver: workers start from
    a clean process that has imported the simulator, not from a copy of the main process)."""

    def __init__(self, spec: str, workers: int | None = None):
        self.spec = spec
        self.workers = workers or _cpu_count()
        self.pool = None

    def _new_pool(self):
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(["marine_ftc._campaign_preload"])
        return ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=ctx,
            initializer=_pool_init,
            initargs=(self.spec, os.getpid()),
        )

    def run(self, chunks):
        from concurrent.futures import FIRST_COMPLETED, wait
        from concurrent.futures.process import BrokenProcessPool

        todo = dict(enumerate(chunks))
        restarts = 0
        while todo:
            self.pool = self._new_pool()
            try:
                futures = {self.pool.submit(_pool_task, ch): j for j, ch in todo.items()}
                pending = set(futures)
                while pending:
                    done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
                    for fut in done:
                        res = fut.result()
                        del todo[futures[fut]]
                        yield res
            except BrokenProcessPool:
                # a worker died (OOM killer, a signal): restart the pool, resubmit what is left
                restarts += 1
                self._shutdown()
                if restarts > 3:
                    raise CampaignError(
                        "the process pool broke four times; stopping (finished runs are kept)"
                    ) from None
                continue
            self._shutdown(wait=True)

    def _shutdown(self, wait: bool = False) -> None:
        pool, self.pool = self.pool, None
        if pool is None:
            return
        procs = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=wait, cancel_futures=True)
        if not wait:
            for p in procs:  # running chunks are abandoned: they are not finished runs
                with contextlib.suppress(Exception):
                    p.terminate()
            for p in procs:
                with contextlib.suppress(Exception):
                    p.join(5)

    def stop(self) -> None:
        self._shutdown(wait=False)


def _load_spec(spec: str) -> str:
    return spec


class DaskExecutor(Executor):
    """A Dask distributed cluster: ``address`` (``tcp://host:port``), a ``Client``, or a
    ``LocalCluster``.  A lost worker's chunks are rerun elsewhere by the scheduler."""

    def __init__(self, spec: str, scheduler):
        from distributed import Client

        self.spec = spec
        self._own = False
        if isinstance(scheduler, Client):
            self.client = scheduler
        elif isinstance(scheduler, str):
            try:
                self.client = Client(scheduler, timeout="20s")
            except OSError as exc:
                raise CampaignError(
                    f"cannot reach the Dask scheduler at {scheduler}: {exc}"
                ) from None
            self._own = True
        else:  # a cluster object
            self.client = Client(scheduler)
            self._own = True
        self.workers = max(
            1,
            sum(
                w.get("nthreads", 1)
                for w in self.client.scheduler_info().get("workers", {}).values()
            ),
        )
        self.futures = []

    def run(self, chunks):
        from distributed import as_completed

        c = self.client
        spec_key = f"marine-ftc-spec-{uuid.uuid4().hex}"
        # a task (not scattered data): if the worker holding it dies, the scheduler recomputes it
        spec_f = c.submit(_load_spec, self.spec, key=spec_key, pure=False)
        self.futures = [
            c.submit(run_pairs, spec_f, ch, pure=False, key=f"marine-ftc-chunk-{uuid.uuid4().hex}")
            for ch in chunks
        ]
        ac = as_completed(self.futures, with_results=True, raise_errors=False)
        failures = []
        for fut, res in ac:
            if fut.status == "error":
                failures.append(res if isinstance(res, BaseException) else fut.exception())
                continue
            fut.release()
            yield res
        spec_f.release()
        if failures:
            raise CampaignError(
                f"{len(failures)} chunk(s) failed on the cluster (first: "
                f"{failures[0]!r}); finished runs are kept, rerun with --resume"
            )

    def stop(self) -> None:
        with contextlib.suppress(Exception):
            self.client.cancel(self.futures)
        self.close()

    def close(self) -> None:
        if self._own:
            with contextlib.suppress(Exception):
                self.client.close()


def _cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


# ----------------------------------------------------------------------------- the campaign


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
        if old.base != camp.base:
            changed = _changed_keys(old.base, camp.base)
            more = ", ..." if len(changed) > 4 else ""
            notes.append(
                f"the base scenario has changed since this campaign started "
                f"({', '.join(changed[:4])}{more}); continuing with the stored one"
            )
            camp = camp.model_copy(update={"base": old.base})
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
        from marine_ftc.campaign_report import write_report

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


def comparable(df: pd.DataFrame) -> pd.DataFrame:
    """The table without its timing columns (what must be identical between executions)."""
    return normalize_table(df.drop(columns=[c for c in TIMING_COLUMNS if c in df]))
