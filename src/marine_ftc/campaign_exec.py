"""Deprecated: import from marine_ftc.campaign.

Running a campaign (storage, executors, :func:`run_campaign`) now lives in
:mod:`marine_ftc.campaign.store`, :mod:`marine_ftc.campaign.executors` and
:mod:`marine_ftc.campaign.runner`; this module re-exports their public names.
"""

from marine_ftc.campaign.executors import (
    MAX_CHUNK,
    DaskExecutor,
    Executor,
    PoolExecutor,
    SerialExecutor,
    make_chunks,
)
from marine_ftc.campaign.runner import CampaignOutcome, prepare_directory, run_campaign
from marine_ftc.campaign.store import KEY, TIMING_COLUMNS, RunStore, comparable, normalize_table

__all__ = [
    "KEY",
    "MAX_CHUNK",
    "TIMING_COLUMNS",
    "CampaignOutcome",
    "DaskExecutor",
    "Executor",
    "PoolExecutor",
    "RunStore",
    "SerialExecutor",
    "comparable",
    "make_chunks",
    "normalize_table",
    "prepare_directory",
    "run_campaign",
]
