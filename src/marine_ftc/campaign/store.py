"""Storage of a campaign's rows, durable as runs finish (:class:`RunStore`).

In the output directory ``DIR``:

- ``DIR/campaign.json``: the campaign, base scenario resolved (what ``--resume`` checks);
- ``DIR/runs/part-*.parquet``: one small file per finished chunk of runs, written to a temporary
  name, flushed to disk and renamed (``os.replace`` is atomic), so a SIGKILL at any instant
  leaves either the whole chunk or nothing;
- ``DIR/runs.parquet``: the consolidated table (parts merged at the end of a campaign and by
  ``campaign compare``; the parts are deleted only after it is safely on disk).

The table is always read as runs.parquet plus every part, duplicates of a (run, controller)
pair dropped, so no interruption can lose or duplicate a finished run.
"""

from __future__ import annotations

import contextlib
import json
import os
import time
import uuid
from pathlib import Path

import pandas as pd

from marine_ftc.campaign.plan import campaign_spec
from marine_ftc.campaign.spec import Campaign, later_keys_as_before
from marine_ftc.errors import ConfigError

KEY = ["run", "controller"]
#: columns that vary from one execution to the next (excluded when comparing tables)
TIMING_COLUMNS = ("wall_time_s", "worker_time_s", "worker_cpu_s")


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
        """The stored campaign; a key of pefc-fa's section added since it was stored reads as
        it did before it existed (:func:`.spec.later_keys_as_before`), so resumed and rechecked
        runs are made as the stored ones were."""
        if not self.campaign_file.exists():
            raise ConfigError(str(self.out), "not a campaign directory (no campaign.json)")
        camp = Campaign.model_validate_json(self.campaign_file.read_text())
        if isinstance(camp.base, dict):
            camp = camp.model_copy(update={"base": later_keys_as_before(camp.base)})
        return camp

    def save_campaign(self, camp: Campaign) -> None:
        _atomic_text(json.dumps(json.loads(campaign_spec(camp)), indent=1), self.campaign_file)


def comparable(df: pd.DataFrame) -> pd.DataFrame:
    """The table without its timing columns (what must be identical between executions)."""
    return normalize_table(df.drop(columns=[c for c in TIMING_COLUMNS if c in df]))
