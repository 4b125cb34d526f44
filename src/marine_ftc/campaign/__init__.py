"""Campaigns: a base scenario plus what varies -- random draws (Monte Carlo) and grids (sweeps) --
run for several controllers, on this machine or a Dask cluster (see ``docs/campaigns.md``).

The modules, from the file to the report:

- :mod:`~marine_ftc.campaign.paths`: dotted paths into a scenario dict;
- :mod:`~marine_ftc.campaign.spec`: the campaign model (:class:`Campaign`), its base scenario
  and controller names; ``example.toml``, the commented example (:data:`EXAMPLE`);
- :mod:`~marine_ftc.campaign.plan`: :class:`CampaignPlan`, the runs by index (seeds, draws,
  fault draws) and the check that they make valid scenarios for every controller;
- :mod:`~marine_ftc.campaign.load`: :func:`validate_campaign`, :func:`validate_campaigns`, :func:`load_campaign`;
- :mod:`~marine_ftc.campaign.worker`: what a worker does (:func:`run_pairs`, warm-up);
- :mod:`~marine_ftc.campaign.store`: the run table on disk (:class:`RunStore`);
- :mod:`~marine_ftc.campaign.executors`: this process, a process pool, a Dask cluster;
- :mod:`~marine_ftc.campaign.runner`: :func:`run_campaign`;
- :mod:`~marine_ftc.campaign.report`, :mod:`~marine_ftc.campaign.plots`: survival,
  distributions, Markdown, the rich table, the plots.
"""

from marine_ftc.campaign.executors import (
    MAX_CHUNK,
    DaskExecutor,
    Executor,
    PoolExecutor,
    SerialExecutor,
    make_chunks,
)
from marine_ftc.campaign.load import load_campaign, validate_campaign, validate_campaigns
from marine_ftc.campaign.paths import parse_path, set_path
from marine_ftc.campaign.plan import (
    SEVERITY_BINS,
    CampaignPlan,
    campaign_spec,
    fault_severity,
    plan_from_spec,
)
from marine_ftc.campaign.plots import write_plots
from marine_ftc.campaign.report import (
    CONTROLLER_HEADER,
    DISTRIBUTIONS,
    QUANTILES,
    SHORT_HEADER,
    Z95,
    compare_table,
    console,
    controller_rows,
    fault_columns,
    summarize,
    summary_markdown,
    survived,
    wilson_interval,
)
from marine_ftc.campaign.runner import CampaignOutcome, prepare_directory, run_campaign, write_report
from marine_ftc.campaign.spec import (
    EXAMPLE,
    EXAMPLES,
    Campaign,
    ControllerSpec,
    Draw,
    FaultDraws,
    check_controllers,
    resolve_base,
)
from marine_ftc.campaign.store import KEY, TIMING_COLUMNS, RunStore, comparable, normalize_table
from marine_ftc.campaign.worker import flatten_metrics, run_pair, run_pairs, warm_up, warm_up_kernels

__all__ = [
    "CONTROLLER_HEADER",
    "DISTRIBUTIONS",
    "EXAMPLE",
    "EXAMPLES",
    "KEY",
    "MAX_CHUNK",
    "QUANTILES",
    "SEVERITY_BINS",
    "SHORT_HEADER",
    "TIMING_COLUMNS",
    "Z95",
    "Campaign",
    "CampaignOutcome",
    "CampaignPlan",
    "ControllerSpec",
    "DaskExecutor",
    "Draw",
    "Executor",
    "FaultDraws",
    "PoolExecutor",
    "RunStore",
    "SerialExecutor",
    "campaign_spec",
    "check_controllers",
    "comparable",
    "compare_table",
    "console",
    "controller_rows",
    "fault_columns",
    "fault_severity",
    "flatten_metrics",
    "load_campaign",
    "make_chunks",
    "normalize_table",
    "parse_path",
    "plan_from_spec",
    "prepare_directory",
    "resolve_base",
    "run_campaign",
    "run_pair",
    "run_pairs",
    "set_path",
    "summarize",
    "summary_markdown",
    "survived",
    "validate_campaign",
    "validate_campaigns",
    "warm_up",
    "warm_up_kernels",
    "wilson_interval",
    "write_plots",
    "write_report",
]
