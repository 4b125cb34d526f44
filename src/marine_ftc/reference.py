"""Reference trajectories (pose and its first two time derivatives): see
:mod:`marine_ftc.config.references`, where the records and their closed-form geometry live."""

from marine_ftc.config.references import (
    REF_NAMES,
    Circle,
    Lawnmower,
    Line,
    Reference,
    Station,
    Trapezoid,
    trapezoid_y,
)

__all__ = ["REF_NAMES", "Circle", "Lawnmower", "Line", "Reference", "Station", "Trapezoid", "trapezoid_y"]
