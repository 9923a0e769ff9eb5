"""A self-contained HTML page of a report :class:`~slumplab.reports.document.Document`.

The page is written by a few lines of code rather than a template engine: the report model
holds only plain text, numbers and base64 PNGs, never markup, so a template language would
add a dependency and a template file without removing any code.  Escaping is guaranteed by
construction: the only markup is the fixed tag literals below, and every piece of text from
the document reaches the page through :func:`esc` (:func:`html.escape` with quotes), in one
place each (:func:`_block`).  Figures are embedded as ``data:image/png;base64`` (the model
checked the text is base64); one of several panels side by side (wider than
:data:`WIDE_ASPECT` times its height) spans the page.  The page opens with a table of
contents; long lists, and every table of more than :data:`FOLD_ROWS` rows, sit in
collapsed ``<details>``; table cells wrap, so a table fits a 1000 px window.
"""

from __future__ import annotations

import html

from .blocks import Document, Figure, Paragraph, Section, Table, cell_text

_CSS = """
*{box-sizing:border-box}
body{font-family:system-ui,sans-serif;margin:0 auto;padding:1em 1.5em;max-width:1200px;
color:#222}
table{border-collapse:collapse;margin:0.5em 0 1.5em 0;font-size:0.85em;max-width:100%}
th,td{border:1px solid #ccc;padding:2px 5px;text-align:left;vertical-align:top;
overflow-wrap:anywhere;min-width:2.5em}
th{background:#f0f0f0;overflow-wrap:normal;hyphens:auto}
td.pass{background:#e3f6e3}td.fail{background:#fbe0e0}td.inconclusive{background:#fff1d6}
td.notmeasured,td.notyet{background:#f3f3f3;color:#666}
td.long{min-width:8em}
figure{display:inline-block;margin:0.5em;vertical-align:top;max-width:48%}
figure.wide{display:block;max-width:100%;margin:0.5em 0}
figure.wide img{width:100%}
figcaption{font-size:0.8em;color:#444}
img{max-width:100%;height:auto}
nav.toc{font-size:0.9em;border:1px solid #ddd;padding:0.3em 1em;margin:1em 0}
nav.toc ul{margin:0.2em 0;padding-left:1.2em}
details{margin:0.5em 0 1em 0}
summary{cursor:pointer;font-weight:600}
.small{font-size:0.8em;color:#555}
"""

#: A figure at least this much wider than tall (several panels side by side) spans the page.
WIDE_ASPECT = 1.6
#: A column with a cell longer than this many characters (a reason, a quote) is kept wide.
LONG_CELL = 60
#: A table of more rows than this is shown folded (a collapsed ``<details>`` saying how many
#: rows it holds), so that one long list does not make the page unreadable.
FOLD_ROWS = 25


def esc(v) -> str:
    """Escape any value (as :func:`~slumplab.reports.document.cell_text`) for HTML text and
    attributes."""
    return html.escape(cell_text(v), quote=True)


def png_size(png_base64: str) -> tuple[int, int]:
    """(width, height) in pixels of a base64 PNG, from its IHDR chunk; (0, 0) if the text
    is not a PNG."""
    import base64
    import struct

    head = base64.b64decode(png_base64[:44] + "=" * (-len(png_base64[:44]) % 4))
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n":
        return 0, 0
    return struct.unpack(">II", head[16:24])


def _table(t: Table) -> str:
    rows = t.text_rows()
    long = {i for i in range(len(t.head)) if any(len(r[i]) > LONG_CELL for r in rows
                                                  if i < len(r))}
    out = ["<table><tr>" + "".join(f"<th>{esc(h)}</th>" for h in t.head) + "</tr>"]
    for row in rows:
        cells = []
        for i, c in enumerate(row):
            cls = [c.replace(" ", "")] if i == t.verdict_col else []
            cls += ["long"] if i in long else []
            attr = f' class="{esc(" ".join(cls))}"' if cls else ""
            cells.append(f"<td{attr}>{esc(c)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</table>")
    if len(rows) > FOLD_ROWS:
        out = [f"<details><summary>a table of {len(rows)} rows (click to show)</summary>"] + \
            out + ["</details>"]
    return "\n".join(out)


def _anchors(sections) -> dict:
    """A unique page anchor for every section (its key, made unique by a suffix)."""
    seen: dict = {}
    todo = list(sections)
    while todo:
        s = todo.pop(0)
        base, k = s.key, 2
        name = base
        while name in seen.values():
            name, k = f"{base}-{k}", k + 1
        seen[id(s)] = name
        todo = [b for b in s.blocks if isinstance(b, Section)] + todo
    return seen


def _toc(sections, anchors, depth: int = 0) -> str:
    items = []
    for s in sections:
        subs = [b for b in s.blocks if isinstance(b, Section)]
        inner = _toc(subs, anchors, depth + 1) if subs and depth < 1 else ""
        items.append(f'<li><a href="#{esc(anchors[id(s)])}">{esc(s.title)}</a>{inner}</li>')
    return "<ul>" + "".join(items) + "</ul>"


def _block(b, level: int, anchors=None) -> str:
    anchors = anchors if anchors is not None else _anchors([b] if isinstance(b, Section) else [])
    if isinstance(b, Section):
        h = min(level, 6)
        body = [_block(x, level + 1, anchors) for x in b.blocks]
        aid = esc(anchors[id(b)])
        if b.collapsed:
            return "\n".join([f'<details id="{aid}"><summary>{esc(b.title)}</summary>']
                             + body + ["</details>"])
        return "\n".join([f"<h{h} id=\"{aid}\">{esc(b.title)}</h{h}>"] + body)
    if isinstance(b, Table):
        return _table(b)
    if isinstance(b, Figure):
        w, hgt = png_size(b.png_base64)
        cls = ' class="wide"' if hgt and w / hgt >= WIDE_ASPECT else ""
        return (f'<figure{cls}><img alt="{esc(b.caption)}" src="data:image/png;base64,'
                f'{esc(b.png_base64)}"><figcaption>{esc(b.caption)}</figcaption></figure>')
    if isinstance(b, Paragraph):
        return f"<p class='small'>{esc(b.text)}</p>" if b.note else f"<p>{esc(b.text)}</p>"
    raise TypeError(f"not a report block: {type(b).__name__}")


def render_html(doc: Document) -> str:
    """The report page of a document: a table of contents linking every section, every
    block (figures included; collapsed sections folded in ``<details>``) and the software
    versions in the footer."""
    anchors = _anchors(doc.sections)
    p = [f"<!DOCTYPE html><html><head><meta charset='utf-8'>"
         f"<meta name='viewport' content='width=device-width'><title>{esc(doc.title)}</title>"
         f"<style>{_CSS}</style></head><body>", f"<h1>{esc(doc.title)}</h1>",
         "<ul>" + "".join(f"<li><b>{esc(k)}:</b> {esc(v)}</li>" for k, v in doc.meta) + "</ul>",
         f"<nav class='toc'><b>Contents</b>{_toc(doc.sections, anchors)}</nav>"]
    p += [_block(s, 2, anchors) for s in doc.sections]
    if doc.footer:
        p.append(f"<footer class='small'><hr>{esc(doc.footer)}</footer>")
    p.append("</body></html>")
    return "\n".join(p)


def study_tables_html(cost=None, stability=None) -> str:
    """HTML fragment with the sections of a cost and/or a stability study (their JSON
    dicts); empty string when neither is given."""
    from .document import cost_study_section, stability_study_section
    secs = ([cost_study_section(cost)] if cost else []) + \
        ([stability_study_section(stability)] if stability else [])
    return "\n".join(_block(s, 2) for s in secs)


__all__ = ["render_html", "esc", "png_size", "study_tables_html", "WIDE_ASPECT", "LONG_CELL",
           "FOLD_ROWS"]
