"""Deprecated (kept for one release): import from :mod:`marine_ftc.campaign`, where running a
campaign lives (:mod:`~marine_ftc.campaign.store`, :mod:`~marine_ftc.campaign.executors`,
:mod:`~marine_ftc.campaign.runner`)."""

import marine_ftc.campaign as _target


def __getattr__(name: str):
    """Every public name of marine_ftc.campaign, looked up on use (no second list to keep in step)."""
    return getattr(_target, name)
