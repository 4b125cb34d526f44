"""Reading a campaign: a TOML file or a dict -> a checked :class:`~marine_ftc.campaign.spec.Campaign`.

Validation has two layers: the model checks the file's own content
(:mod:`marine_ftc.campaign.spec`), then the plan checks that its paths exist and its draws
make valid scenarios for every controller (:meth:`~marine_ftc.campaign.plan.CampaignPlan.check`).
"""

from __future__ import annotations

import copy
from pathlib import Path

from pydantic import ValidationError

from marine_ftc.campaign.plan import CampaignPlan
from marine_ftc.campaign.spec import Campaign, _campaign_lines, resolve_base
from marine_ftc.errors import ConfigError
from marine_ftc.scenario import read_toml


def validate_campaign(data: dict, root: Path | None = None) -> Campaign:
    """Validate a dict (parsed TOML) into a :class:`Campaign` with its base resolved to an
    inline table and checked (draws, grid points).  Raises :class:`ConfigError` naming the field.

    ``root`` is the directory relative ``base`` paths are read from.  Controller names are
    checked against the registry by :func:`check_controllers` (they may be registered later).
    """
    try:
        camp = Campaign.model_validate(data)
    except ValidationError as exc:
        raise ConfigError.from_lines(_campaign_lines(exc)) from None
    camp = camp.model_copy(update={"base": resolve_base(camp.base, root)})
    CampaignPlan(camp).check()
    return camp


def validate_campaigns(datas: dict[str, dict]) -> dict[str, Campaign]:
    """Validate several named campaign dicts (the parts of a suite or a study; each left as
    given).  A problem is raised as one :class:`ConfigError` whose lines start with the part's
    name."""
    camps = {}
    for name, data in datas.items():
        try:
            camps[name] = validate_campaign(copy.deepcopy(data))
        except ConfigError as exc:
            raise ConfigError.from_lines([f"{name}: {ln}" for ln in exc.lines]) from None
    return camps


def load_campaign(path: str | Path, runs: int | None = None) -> Campaign:
    """Read and validate a campaign TOML file; ``runs`` overrides its number of draws."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(str(path), "no such campaign file")
    data = read_toml(p)
    if runs is not None:
        if runs < 1:
            raise ConfigError("--runs", f"must be >= 1, got {runs}")
        data["runs"] = runs
    return validate_campaign(data, root=p.parent)
