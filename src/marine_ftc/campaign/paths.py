"""Dotted paths into a scenario dict: ``'controller.kinematic.k1'``, ``'disturbance.amplitude[0]'``.

A campaign names what it sets (``fixed``, ``grid``, ``draws``) by such paths; :func:`set_path`
refuses a path that does not exist, so a typo is an error, not a silently ignored key.
"""

from __future__ import annotations

import re


def overlaps(a: str, b: str) -> bool:
    """Whether two dotted paths name the same value or one lies inside the other
    (``'controller.pefc'`` and ``'controller.pefc.delta'``, ``'x'`` and ``'x[0]'``)."""
    return a == b or any(a.startswith(b + c) or b.startswith(a + c) for c in ".[")


def _flatten(d: dict, prefix: str = "") -> dict:
    """Nested tables -> dotted paths (``{'a': {'b': 1}}`` -> ``{'a.b': 1}``)."""
    out = {}
    for k, v in d.items():
        key = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, dict):
            out.update(_flatten(v, key))
        else:
            out[key] = v
    return out


_PATH_RE = re.compile(r"^[A-Za-z_]\w*(\.[A-Za-z_]\w*|\[\d+\])*$")
_TOKEN_RE = re.compile(r"([A-Za-z_]\w*)|\[(\d+)\]")


def parse_path(path: str) -> list:
    """``'a.b[2].c'`` -> ``['a', 'b', 2, 'c']``."""
    if not isinstance(path, str) or not _PATH_RE.match(path):
        raise ValueError(
            f"'{path}' is not a dotted path like 'controller.kinematic.k1' or "
            "'disturbance.amplitude[0]'"
        )
    return [name if name else int(idx) for name, idx in _TOKEN_RE.findall(path)]


def _locate(root, tokens: list):
    """(container, last token) of a path in nested dicts/lists; KeyError if it does not exist."""
    node = root
    for j, tok in enumerate(tokens):
        where = _join(tokens[:j]) or "the scenario"
        if isinstance(tok, int):
            if not isinstance(node, list) or tok >= len(node):
                raise KeyError(f"{where} has no element [{tok}]")
        elif not isinstance(node, dict) or tok not in node:
            known = ", ".join(node) if isinstance(node, dict) else ""
            raise KeyError(f"{where} has no key '{tok}'" + (f" (keys: {known})" if known else ""))
        if j == len(tokens) - 1:
            return node, tok
        node = node[tok]
    raise KeyError("empty path")


def set_path(root: dict, path: str, value) -> None:
    """Set ``path`` in the nested dict ``root``; the key must exist (typos are errors).

    A scalar set on a list is used for every element."""
    node, last = _locate(root, parse_path(path))
    target = node[last]
    if isinstance(target, list) and not isinstance(value, list | tuple):
        value = [value] * len(target)
    node[last] = list(value) if isinstance(value, tuple) else value


def get_path(root, path: str, default=None):
    """The value at ``path`` in nested dicts/lists (the object itself, not a copy), or
    ``default`` where the path does not exist."""
    try:
        node, last = _locate(root, parse_path(path))
    except KeyError:
        return default
    return node[last]


def _join(tokens) -> str:
    out = ""
    for t in tokens:
        out += f"[{t}]" if isinstance(t, int) else ("." if out else "") + t
    return out
