"""Markdown and self-contained, interactive HTML reports.

The HTML works offline and loads nothing: PNG figures are embedded as base64,
interactive figures are plotly with plotly.js inlined once (``include_plotlyjs=True``
on the first, no CDN), tables sort on a click of their header (a few lines of inline
JS) and scroll sideways when wide, and paragraphs are rendered from their inline
markdown (code, bold, italics, links).
"""

from __future__ import annotations

import base64
import html
import re
from pathlib import Path
from typing import Any, Sequence

CSS = """body{font-family:system-ui,-apple-system,Segoe UI,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}
.scroll{overflow-x:auto;max-width:100%;margin:1em 0}table{border-collapse:collapse;font-size:0.85em;white-space:nowrap}
th,td{border:1px solid #ccc;padding:3px 7px;text-align:right}th{background:#f3f3f3;cursor:pointer;position:sticky;top:0}
th.asc::after{content:" \\25B2"}th.desc::after{content:" \\25BC"}td:first-child,th:first-child{text-align:left}
img{max-width:100%;margin:0.5em 0}figure{margin:1em 0}figcaption{font-size:0.85em;color:#555}
.warn{color:#a33}code{background:#f5f5f5;padding:1px 4px}ul.verdict li{margin:0.3em 0}"""

# Sort a table by the clicked column: numbers numerically, "-" (missing) last, text alphabetically.
SORT_JS = """document.querySelectorAll('table.sortable').forEach(function(t){
 t.querySelectorAll('th').forEach(function(th,i){th.addEventListener('click',function(){
  var asc=!th.classList.contains('asc');t.querySelectorAll('th').forEach(function(h){h.classList.remove('asc','desc')});
  th.classList.add(asc?'asc':'desc');var body=t.tBodies[0];var rows=Array.prototype.slice.call(body.rows);
  function key(r){var s=r.cells[i].textContent.trim();var n=parseFloat(s);return s==='-'?null:(isNaN(n)||!/^[-+0-9.eE]+$/.test(s)?s:n)}
  rows.sort(function(a,b){var x=key(a),y=key(b);if(x===null)return 1;if(y===null)return -1;
   if(typeof x===typeof y)return (x<y?-1:x>y?1:0)*(asc?1:-1);return (typeof x==='number'?-1:1)*(asc?1:-1)});
  rows.forEach(function(r){body.appendChild(r)})})})});"""


def fmt(v: Any, digits: int = 4) -> str:
    if v is None or (isinstance(v, float) and v != v):
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    return str(v)


_INLINE = [  # after escaping, outside code spans
    (re.compile(r"\*\*([^*]+)\*\*"), lambda m: f"<strong>{m.group(1)}</strong>"),
    (re.compile(r"(?<![*\w])\*([^*\s][^*]*)\*(?![*\w])"), lambda m: f"<em>{m.group(1)}</em>"),
    (re.compile(r"\[([^\]]+)\]\(([^)\s]+)\)"), lambda m: f"<a href=\"{m.group(2)}\">{m.group(1)}</a>"),
]


def inline_markdown(text: str) -> str:
    """Escaped HTML of one paragraph's inline markdown (code spans first: nothing inside them is markup)."""
    parts = re.split(r"(`[^`]+`)", text)
    out = []
    for part in parts:
        if part.startswith("`") and part.endswith("`") and len(part) > 1:
            out.append(f"<code>{html.escape(part[1:-1])}</code>")
            continue
        s = html.escape(part, quote=False)
        for pattern, repl in _INLINE:
            s = pattern.sub(repl, s)
        out.append(s)
    return "".join(out)


class Report:
    """Collects sections once and renders both Markdown and HTML."""

    def __init__(self, title: str) -> None:
        self.title = title
        self.blocks: list[tuple[str, Any]] = []

    def heading(self, text: str, level: int = 2) -> None:
        self.blocks.append(("h", (level, text)))

    def para(self, text: str) -> None:
        self.blocks.append(("p", text))

    def bullets(self, items: Sequence[str]) -> None:
        self.blocks.append(("ul", list(items)))

    def table(self, rows: Sequence[dict[str, Any]], columns: Sequence[str] | None = None) -> None:
        rows = list(rows)
        if columns is None:
            columns = list(dict.fromkeys(k for r in rows for k in r))
        self.blocks.append(("table", (list(columns), rows)))

    def figure(self, path: Path, caption: str, rel_to: Path | None) -> None:
        self.blocks.append(("img", (Path(path), caption, Path(rel_to) if rel_to is not None else None)))

    def plotly(self, fig, caption: str) -> None:
        """An interactive figure (HTML only; the Markdown names it)."""
        self.blocks.append(("plotly", (fig, caption)))

    def markdown(self) -> str:
        out = [f"# {self.title}", ""]
        for kind, data in self.blocks:
            if kind == "h":
                out += ["#" * data[0] + " " + data[1], ""]
            elif kind == "p":
                out += [data, ""]
            elif kind == "ul":
                out += [f"- {item}" for item in data] + [""]
            elif kind == "table":
                cols, rows = data
                out.append("| " + " | ".join(cols) + " |")
                out.append("|" + "|".join("---" for _ in cols) + "|")
                for r in rows:
                    out.append("| " + " | ".join(fmt(r.get(c)) for c in cols) + " |")
                out.append("")
            elif kind == "img":
                path, caption, rel = data
                target = path.relative_to(rel).as_posix() if rel is not None else path.as_posix()
                out += [f"![{caption}]({target})", "", f"*{caption}*", ""]
            elif kind == "plotly":
                out += [f"*{data[1]} (interactive in report.html)*", ""]
        return "\n".join(out)

    def html(self) -> str:
        import plotly.io as pio

        out = [f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(self.title)}</title><style>{CSS}</style></head><body>",
               f"<h1>{html.escape(self.title)}</h1>"]
        plotly_js_done = False
        for kind, data in self.blocks:
            if kind == "h":
                out.append(f"<h{data[0]}>{inline_markdown(data[1])}</h{data[0]}>")
            elif kind == "p":
                out.append(f"<p>{inline_markdown(data)}</p>")
            elif kind == "ul":
                out.append("<ul>" + "".join(f"<li>{inline_markdown(i)}</li>" for i in data) + "</ul>")
            elif kind == "table":
                cols, rows = data
                out.append("<div class='scroll'><table class='sortable'><thead><tr>" + "".join(f"<th>{html.escape(c)}</th>" for c in cols) + "</tr></thead><tbody>")
                for r in rows:
                    out.append("<tr>" + "".join(f"<td>{html.escape(fmt(r.get(c)))}</td>" for c in cols) + "</tr>")
                out.append("</tbody></table></div>")
            elif kind == "img":
                path, caption, _ = data
                b64 = base64.b64encode(path.read_bytes()).decode()
                out.append(f"<figure class='pf-figure'><img alt='{html.escape(caption)}' src='data:image/png;base64,{b64}'>"
                           f"<figcaption>{html.escape(caption)}</figcaption></figure>")
            elif kind == "plotly":
                fig, caption = data
                div = pio.to_html(fig, full_html=False, include_plotlyjs=not plotly_js_done, config={"responsive": True, "displaylogo": False})
                plotly_js_done = True
                out.append(f"<figure class='pf-figure pf-plotly'>{div}<figcaption>{html.escape(caption)}</figcaption></figure>")
        out.append(f"<script>{SORT_JS}</script></body></html>")
        return "\n".join(out)
