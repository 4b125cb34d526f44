"""Deprecated (kept for one release): import from :mod:`marine_ftc.campaign`, where the campaign
report lives (:mod:`~marine_ftc.campaign.report`, :mod:`~marine_ftc.campaign.plots`)."""

import marine_ftc.campaign as _target


def __getattr__(name: str):
    """Every public name of marine_ftc.campaign, looked up on use (no second list to keep in step)."""
    return getattr(_target, name)
