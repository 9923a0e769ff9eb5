"""A self-contained HTML page of a report :class:`~slumplab.reports.document.Document`.

The page is written by a few lines of code rather than a template engine: the report model
holds only plain text, numbers and base64 PNGs, never markup, so a template language would
add a dependency and a template file without removing any code.  Escaping is guaranteed by
construction: the only markup is the fixed tag literals below, and every piece of text from
the document reaches the page through :func:`esc` (:func:`html.escape` with quotes), in one
place each (:func:`_block`).  Figures are embedded as ``data:image/png;base64`` (the model
checked the text is base64).
"""

from __future__ import annotations

import html

from .blocks import Document, Figure, Paragraph, Section, Table, cell_text

_CSS = """
body{font-family:system-ui,sans-serif;margin:2em;max-width:1200px;color:#222}
table{border-collapse:collapse;margin:0.5em 0 1.5em 0;font-size:0.85em}
th,td{border:1px solid #ccc;padding:2px 6px;text-align:left;vertical-align:top}
th{background:#f0f0f0}
td.pass{background:#e3f6e3}td.fail{background:#fbe0e0}td.inconclusive{background:#fff1d6}
td.notmeasured,td.notyet{background:#f3f3f3;color:#666}
figure{display:inline-block;margin:0.5em;vertical-align:top}
figcaption{font-size:0.8em;color:#444;max-width:520px}
img{max-width:560px}
.small{font-size:0.8em;color:#555}
"""


def esc(v) -> str:
    """Escape any value (as :func:`~slumplab.reports.document.cell_text`) for HTML text and
    attributes."""
    return html.escape(cell_text(v), quote=True)


def _table(t: Table) -> str:
    out = ["<table><tr>" + "".join(f"<th>{esc(h)}</th>" for h in t.head) + "</tr>"]
    for row in t.text_rows():
        cells = []
        for i, c in enumerate(row):
            cls = f' class="{esc(c.replace(" ", ""))}"' if i == t.verdict_col else ""
            cells.append(f"<td{cls}>{esc(c)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</table>")
    return "\n".join(out)


def _block(b, level: int) -> str:
    if isinstance(b, Section):
        h = min(level, 6)
        return "\n".join([f"<h{h} id=\"{esc(b.key)}\">{esc(b.title)}</h{h}>"]
                         + [_block(x, level + 1) for x in b.blocks])
    if isinstance(b, Table):
        return _table(b)
    if isinstance(b, Figure):
        return (f'<figure><img alt="{esc(b.caption)}" src="data:image/png;base64,'
                f'{esc(b.png_base64)}"><figcaption>{esc(b.caption)}</figcaption></figure>')
    if isinstance(b, Paragraph):
        return f"<p class='small'>{esc(b.text)}</p>" if b.note else f"<p>{esc(b.text)}</p>"
    raise TypeError(f"not a report block: {type(b).__name__}")


def render_html(doc: Document) -> str:
    """The report page of a document (every block, figures included; the software
    versions in the footer)."""
    p = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{esc(doc.title)}</title>"
         f"<style>{_CSS}</style></head><body>", f"<h1>{esc(doc.title)}</h1>",
         "<ul>" + "".join(f"<li><b>{esc(k)}:</b> {esc(v)}</li>" for k, v in doc.meta) + "</ul>"]
    p += [_block(s, 2) for s in doc.sections]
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


__all__ = ["render_html", "esc", "study_tables_html"]
