"""pydantic's validation errors as one line per field: ``"path.to.field: problem"``."""

from __future__ import annotations

from pydantic import ValidationError


def _format_loc(loc) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _is_member_tag(part) -> bool:
    """Union-member labels pydantic puts in error paths: 'float', 'list[float]', 'function-after'."""
    if not isinstance(part, str):
        return False
    return (part in _TAGS or part in ("function-after", "tagged-union", "float", "int", "str", "bool")
            or "[" in part or part.startswith(("function-", "constrained-")))


def pydantic_lines(exc: ValidationError) -> list[str]:
    found: dict[tuple, str] = {}
    for err in exc.errors():
        # drop union/discriminator labels, e.g. faults[0].stuck.bias -> faults[0].bias and
        # thrusters.theta_max.list[float] -> thrusters.theta_max; one line per field
        loc = tuple(p for p in err["loc"] if not _is_member_tag(p))
        if loc in found:
            continue
        msg = err["msg"].removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            msg = "unknown key"
        elif err["type"] == "missing":
            msg = "required key is missing"
        found[loc] = msg
    # a union reports each member; keep the most specific path (noise_power[1] over noise_power)
    keep = [loc for loc in found
            if not any(other != loc and other[:len(loc)] == loc for other in found)]
    return [f"{_format_loc(loc) or '<top>'}: {found[loc]}" for loc in keep]


_TAGS = {"normal", "loss_of_effectiveness", "stuck", "interruption", "poor_contact",
         "trapezoid", "line", "circle", "lawnmower", "station"}


_pydantic_lines = pydantic_lines  # the name other modules used
