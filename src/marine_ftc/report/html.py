"""One self-contained HTML page from a title and sections: text, tables, figures.

The page needs nothing but itself: figures are embedded as base64 PNG ``data:`` URIs, the style
sheet is inline, there is no script, font or external link. Every text is escaped with
:func:`html.escape`; nothing a caller passes is ever read as HTML.

API (what ``marine-ftc reproduce`` and ``marine-ftc benchmark`` use)::

    from marine_ftc.report.html import Figure, Section, Table, render_html, write_html

    page = render_html("Scorecard", [
        Section("Results", [
            "Plain text; blank lines separate paragraphs, `- ` starts a list item,\\n"
            "`code`, **bold** and *italic* work; pipe tables (| a | b |) too.",
            Table(["controller", "RMS (m)"], [["pefc", 0.0123], ["aofc", 0.018]],
                  caption="steady state"),
            Figure("out/fig.png", caption="what it shows"),   # or PNG bytes
        ]),
    ], intro="one paragraph under the title")
    write_html("out/report.html", "Scorecard", sections)      # the same, to a file

- :class:`Section` ``(title, blocks, anchor=None)``: a heading and its blocks; ``anchor`` (by
  default derived from the title) is the id other sections link to with ``[text](#anchor)``.
- A block is a ``str`` (markdown-ish text, below), a :class:`Table` or a :class:`Figure`.
- :class:`Table` ``(header, rows, caption="")``: cells are formatted with ``str`` (``None`` ->
  empty); numbers are right-aligned.
- :class:`Figure` ``(image, caption="", alt=None)``: ``image`` is PNG bytes or a path to a PNG
  (read when rendered; a missing file raises ``FileNotFoundError``) or SVG text starting with
  ``<svg`` (embedded as a ``data:image/svg+xml`` URI, so it cannot run as markup).

The markdown-ish subset: paragraphs, ``- `` lists, ``### `` sub-headings, pipe tables,
inline `` `code` ``, ``**bold**``, ``*italic*`` and links ``[text](url)`` whose url is
``#anchor``, ``http(s)://`` or a relative path (anything else is shown as text).
"""

from __future__ import annotations

import base64
import html
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Figure", "Section", "Table", "anchor_id", "markdown_html", "render_html", "write_html"]


@dataclass(frozen=True)
class Table:
    """A table from a header and rows of cells (any values; ``None`` is an empty cell)."""

    header: Sequence[object]
    rows: Sequence[Sequence[object]]
    caption: str = ""


@dataclass(frozen=True)
class Figure:
    """A figure: PNG bytes, a path to a PNG, or SVG text; embedded into the page."""

    image: bytes | str | Path
    caption: str = ""
    alt: str | None = None


@dataclass(frozen=True)
class Section:
    """A heading and its blocks (``str`` markdown-ish text, :class:`Table`, :class:`Figure`)."""

    title: str
    blocks: Sequence[str | Table | Figure] = field(default_factory=tuple)
    anchor: str | None = None


_STYLE = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,Helvetica,Arial,sans-serif;
 margin:0 auto;max-width:1100px;padding:1.5em;color:#1b1b1b;line-height:1.45;background:#fff}
h1{font-size:1.7em;border-bottom:3px solid #1f5fa8;padding-bottom:.3em}
h2{font-size:1.3em;margin-top:1.8em;border-bottom:1px solid #ccd;padding-bottom:.2em;color:#1f3f68}
h3{font-size:1.05em;margin-top:1.2em}
nav{background:#f3f6fa;border:1px solid #d6dde8;padding:.6em 1em;border-radius:6px}
nav a{margin-right:1em;white-space:nowrap}
table{border-collapse:collapse;margin:.8em 0;font-size:.88em;display:block;overflow-x:auto}
caption{caption-side:bottom;text-align:left;color:#555;font-size:.9em;padding-top:.3em}
th,td{border:1px solid #c8ced8;padding:.25em .55em;vertical-align:top}
th{background:#e6edf6;text-align:left}
tr:nth-child(even) td{background:#f8fafc}
td.num{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}
td.yes{background:#dff3e2 !important;color:#14532d;font-weight:600}
td.no{background:#fbe3e3 !important;color:#7f1d1d;font-weight:600}
code{background:#eef1f5;padding:0 .25em;border-radius:3px;font-size:.92em}
figure{margin:1.2em 0;text-align:center}
figure img{max-width:100%;height:auto;border:1px solid #dde}
figcaption{color:#444;font-size:.92em}
"""

_NUM = re.compile(r"^[-+]?[\d,]*\.?\d+(e[-+]?\d+)?\s*%?$", re.IGNORECASE)
_INLINE = re.compile(r"`([^`]+)`|\*\*(.+?)\*\*|\*(?!\s)(.+?)(?<!\s)\*|\[([^\]]+)\]\(([^)\s]+)\)")
_SAFE_URL = re.compile(r"^(#[\w\-.]+|https?://[^\s\"'<>]+|[\w\-./]+)$")


def anchor_id(title: str) -> str:
    """The id a section gets from its title: lower case, runs of other characters -> ``-``."""
    return re.sub(r"[^a-z0-9]+", "-", title.lower()).strip("-") or "section"


def _inline(text: str) -> str:
    out, pos = [], 0
    for m in _INLINE.finditer(text):
        out.append(html.escape(text[pos:m.start()]))
        code, bold, em, label, url = m.groups()
        if code is not None:
            out.append(f"<code>{html.escape(code)}</code>")
        elif bold is not None:
            out.append(f"<strong>{_inline(bold)}</strong>")
        elif em is not None:
            out.append(f"<em>{_inline(em)}</em>")
        elif _SAFE_URL.match(url) and not url.lower().startswith(("javascript", "data")):
            out.append(f'<a href="{html.escape(url, quote=True)}">{_inline(label)}</a>')
        else:
            out.append(html.escape(m.group(0)))
        pos = m.end()
    out.append(html.escape(text[pos:]))
    return "".join(out)


def _cell(value: object) -> str:
    text = "" if value is None else str(value)
    cls = ""
    if _NUM.match(text.strip()):
        cls = ' class="num"'
    elif text.strip() in ("yes", "no"):
        cls = f' class="{text.strip()}"'
    return f"<td{cls}>{_inline(text)}</td>"


def _table_html(t: Table) -> str:
    head = "".join(f"<th>{_inline('' if h is None else str(h))}</th>" for h in t.header)
    body = "".join("<tr>" + "".join(_cell(c) for c in row) + "</tr>\n" for row in t.rows)
    cap = f"<caption>{_inline(t.caption)}</caption>" if t.caption else ""
    return f"<table>{cap}<thead><tr>{head}</tr></thead>\n<tbody>\n{body}</tbody></table>"


def _figure_html(f: Figure) -> str:
    img = f.image
    if isinstance(img, str) and img.lstrip().startswith("<svg"):
        uri = "data:image/svg+xml;base64," + base64.b64encode(img.encode()).decode("ascii")
        default_alt = "figure"
    else:
        data = img if isinstance(img, bytes) else Path(img).read_bytes()
        if not data.startswith(b"\x89PNG"):
            raise ValueError("Figure.image: not a PNG (bytes must start with the PNG signature)")
        uri = "data:image/png;base64," + base64.b64encode(data).decode("ascii")
        default_alt = Path(img).name if isinstance(img, str | Path) else "figure"
    alt = html.escape(f.alt if f.alt is not None else (f.caption or default_alt), quote=True)
    cap = f"<figcaption>{_inline(f.caption)}</figcaption>" if f.caption else ""
    return f'<figure><img src="{uri}" alt="{alt}">{cap}</figure>'


def _split_row(line: str) -> list[str]:
    """A pipe-table row's cells; ``\\|`` is a literal bar inside a cell."""
    cells = re.split(r"(?<!\\)\|", line.strip().strip("|"))
    return [c.strip().replace("\\|", "|") for c in cells]


def markdown_html(text: str) -> str:
    """The markdown-ish subset (module docstring) to escaped HTML."""
    out: list[str] = []
    lines = text.splitlines()
    i = 0
    para: list[str] = []

    def flush():
        if para:
            out.append("<p>" + _inline(" ".join(para)) + "</p>")
            para.clear()

    while i < len(lines):
        line = lines[i]
        s = line.strip()
        if not s:
            flush()
            i += 1
        elif s.startswith("|") and i + 1 < len(lines) and re.match(r"^\|?\s*:?-{3,}", lines[i + 1].strip()):
            flush()
            header = _split_row(s)
            i += 2
            rows = []
            while i < len(lines) and lines[i].strip().startswith("|"):
                rows.append(_split_row(lines[i]))
                i += 1
            out.append(_table_html(Table(header, rows)))
        elif s.startswith("- "):
            flush()
            items = []
            while i < len(lines) and lines[i].strip():
                t = lines[i].strip()
                if t.startswith("- "):
                    items.append(t[2:])
                elif items:
                    items[-1] += " " + t
                i += 1
            out.append("<ul>" + "".join(f"<li>{_inline(x)}</li>" for x in items) + "</ul>")
        elif s.startswith("#"):
            flush()
            out.append(f"<h3>{_inline(s.lstrip('#').strip())}</h3>")
            i += 1
        else:
            para.append(s)
            i += 1
    flush()
    return "\n".join(out)


def _block_html(block) -> str:
    if isinstance(block, str):
        return markdown_html(block)
    if isinstance(block, Table):
        return _table_html(block)
    if isinstance(block, Figure):
        return _figure_html(block)
    raise TypeError(f"a section block must be str, Table or Figure, not {type(block).__name__}")


def render_html(title: str, sections: Sequence[Section], *, intro: str = "") -> str:
    """The whole page as a string (UTF-8, no external resource)."""
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             '<meta name="viewport" content="width=device-width, initial-scale=1">',
             f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head><body>",
             f"<h1>{html.escape(title)}</h1>"]
    if intro:
        parts.append(markdown_html(intro))
    ids = [sec.anchor or anchor_id(sec.title) for sec in sections]
    if len(sections) > 1:
        parts.append("<nav>" + " ".join(f'<a href="#{html.escape(a, quote=True)}">{html.escape(s.title)}</a>'
                                       for a, s in zip(ids, sections, strict=True)) + "</nav>")
    for a, sec in zip(ids, sections, strict=True):
        parts.append(f'<section id="{html.escape(a, quote=True)}"><h2>{html.escape(sec.title)}</h2>')
        parts.extend(_block_html(b) for b in sec.blocks)
        parts.append("</section>")
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def write_html(path: str | Path, title: str, sections: Sequence[Section], *, intro: str = "") -> Path:
    """:func:`render_html` written to ``path`` (UTF-8); returns the path."""
    path = Path(path)
    path.write_text(render_html(title, sections, intro=intro), encoding="utf-8")
    return path
