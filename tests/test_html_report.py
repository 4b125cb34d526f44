"""marine_ftc.report.html: one self-contained page; text escaped, figures embedded, no external resource."""

import base64
import io
import re

import numpy as np
import pytest

from marine_ftc.report.html import Figure, Section, Table, anchor_id, markdown_html, render_html, write_html


def _png(colour=(0.1, 0.4, 0.8)) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(2, 1.5), dpi=50)
    ax.plot(np.arange(10), np.arange(10) ** 2, color=colour)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()


def test_text_tables_and_captions_are_escaped():
    evil = '<script>alert("x")</script> & "q"'
    page = render_html(evil, [Section(evil, [evil, Table([evil], [[evil, None, 3.5]], caption=evil),
                                             Figure(_png(), caption=evil, alt=evil)])], intro=evil)
    assert "<script" not in page
    assert page.count("&lt;script&gt;") >= 6
    assert "<td></td>" in page  # None is an empty cell
    assert '<td class="num">3.5</td>' in page


def test_figures_are_embedded_png_from_bytes_and_paths(tmp_path):
    data = _png()
    (tmp_path / "f.png").write_bytes(data)
    page = render_html("t", [Section("s", [Figure(data, "from bytes"), Figure(tmp_path / "f.png", "from a path"),
                                           Figure(str(tmp_path / "f.png"))])])
    uris = re.findall(r'<img src="data:image/png;base64,([^"]+)"', page)
    assert len(uris) == 3 and all(base64.b64decode(u) == data for u in uris)
    with pytest.raises(ValueError, match="not a PNG"):
        render_html("t", [Section("s", [Figure(b"GIF89a...")])])
    with pytest.raises(FileNotFoundError):
        render_html("t", [Section("s", [Figure(tmp_path / "missing.png")])])


def test_svg_is_embedded_as_a_data_uri_never_as_markup():
    svg = '<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10"><rect width="10" height="10"/></svg>'
    page = render_html("t", [Section("s", [Figure(svg, "an svg")])])
    assert "<svg" not in page and "data:image/svg+xml;base64," in page


def test_page_needs_no_external_resource(tmp_path):
    page = write_html(tmp_path / "p.html", "t", [Section("a", ["see [b](#b) and [site](https://example.org)"]),
                                                  Section("b", [Figure(_png())])]).read_text()
    assert "<script" not in page and "<link" not in page and "@import" not in page
    # the only external reference is the link the text asked for, an <a>, never a resource
    srcs = re.findall(r'(?:src|href)="([^"]*)"', page)
    assert all(s.startswith(("data:image/png", "#")) or s == "https://example.org" for s in srcs), srcs
    assert '<a href="#b">b</a>' in page and 'id="b"' in page


def test_markdown_subset():
    out = markdown_html("para one\ncontinues\n\n- item `a<b`\n- **bold** and *em*\n\n"
                        "| x | y \\| z |\n|---|---|\n| 1 | two |\n\n### sub\n[bad](javascript:alert(1))")
    assert "<p>para one continues</p>" in out
    assert "<li>item <code>a&lt;b</code></li>" in out
    assert "<strong>bold</strong>" in out and "<em>em</em>" in out
    assert "<th>y | z</th>" in out and '<td class="num">1</td>' in out and "<td>two</td>" in out
    assert "<h3>sub</h3>" in out
    assert "href" not in out  # an unsafe url stays text


def test_sections_get_anchors_and_a_navigation():
    page = render_html("t", [Section("Table 2"), Section("Claims", anchor="claims")])
    assert anchor_id("The paper's claims") == "the-paper-s-claims"
    assert 'id="table-2"' in page and 'id="claims"' in page and '<a href="#claims">' in page
    with pytest.raises(TypeError, match="block must be"):
        render_html("t", [Section("s", [3.0])])
