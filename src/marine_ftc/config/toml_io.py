"""TOML in and out: reading a file with clear errors, and a complete, commented export."""

from __future__ import annotations

import tomllib
from pathlib import Path

from pydantic import BaseModel

from marine_ftc.config.scenario import Scenario
from marine_ftc.errors import ConfigError


def read_toml(path: Path) -> dict:
    """Parse a TOML file; a syntax or encoding problem is a :class:`ConfigError` naming it."""
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(str(path), f"not valid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise ConfigError(str(path), "not a text file") from None


def to_toml(sc: Scenario, comments: bool = True) -> str:
    """A complete, commented TOML rendering that :func:`load_scenario` reads back identically."""
    import tomlkit

    doc = tomlkit.document()
    if comments:
        doc.add(tomlkit.comment(f"marine-ftc scenario '{sc.name}'. Every key is shown; edit freely."))
        doc.add(tomlkit.comment("Validate with `marine-ftc check FILE`, run with `marine-ftc run FILE`."))
        doc.add(tomlkit.nl())
    _fill(doc, sc, comments)
    return tomlkit.dumps(doc)


def _plain(v):
    if isinstance(v, tuple | list):
        return [_plain(x) for x in v]
    return v


def _fill(container, model: BaseModel, comments: bool) -> None:
    import tomlkit

    fields = type(model).model_fields
    tables = []
    for name, info in fields.items():
        v = getattr(model, name)
        if isinstance(v, BaseModel):
            tables.append((name, info, v))
            continue
        if isinstance(v, list) and v and isinstance(v[0], BaseModel):
            tables.append((name, info, v))
            continue
        if isinstance(v, dict):  # a free table ([controller.params]); absent when empty
            if v:
                tables.append((name, info, v))
            continue
        if v is None:
            if comments:
                container.add(tomlkit.comment(f"{name} = ...  ({info.description or 'optional'}; unset)"))
            continue
        if isinstance(v, list) and not v and name == "faults":
            tables.append((name, info, v))
            continue
        item = tomlkit.item(_plain(v))
        if comments and info.description:
            item.comment(info.description)
        container.add(name, item)
    for name, _info, v in tables:
        if isinstance(v, dict):
            container.add(name, tomlkit.item(v))
            continue
        if isinstance(v, list):
            if not v:
                if comments:
                    container.add(tomlkit.comment(f"no [[{name}]] entries"))
                continue
            aot = tomlkit.aot()
            for rec in v:
                t = tomlkit.table()
                _fill(t, rec, comments)
                aot.append(t)
            container.add(name, aot)
        else:
            t = tomlkit.table()
            if comments and (v.__doc__ or "").strip():
                t.add(tomlkit.comment((v.__doc__ or "").strip().splitlines()[0]))
            _fill(t, v, comments)
            container.add(name, t)
