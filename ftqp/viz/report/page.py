"""One self-contained HTML page: plotly.js embedded once, figures, tables, no network.

A :class:`Page` collects sections in order (headings, paragraphs, verdict banners, key/value
tables, Plotly figures and sortable, filterable tables) and :meth:`Page.write` writes one file
that opens offline: plotly.js is inlined from the installed ``plotly`` package (no CDN), the
figures are JSON handed to ``Plotly.newPlot`` and the table code is a few lines of plain JS.

Each figure's ``<div>`` carries ``data-traces`` (the number of traces it was given) and each data
table ``data-rows``: what the browser test compares with what rendered; ``window.ftqpReady`` is
a promise that resolves when every figure is drawn.
"""

from __future__ import annotations

import html
import json
import logging
import math
import os
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

log = logging.getLogger("ftqp.report")

#: at most this many rows go into one data table (a note says when rows were left out)
MAX_TABLE_ROWS = 20000

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 0 auto; max-width: 1280px;
       padding: 0 1.5rem 3rem; color: #1d2330; }
h1 { font-size: 1.6rem; margin: 1.2rem 0 .4rem; } h2 { font-size: 1.25rem; margin-top: 2rem;
     border-bottom: 1px solid #dde1e8; padding-bottom: .2rem; }
p.note { color: #555d6b; font-size: .9rem; margin: .3rem 0 .6rem; }
nav { font-size: .9rem; margin: .5rem 0 1rem; } nav a { margin-right: 1rem; }
.banner { border-radius: 6px; padding: .7rem 1rem; margin: .8rem 0; font-size: 1.05rem; }
.banner.ok { background: #e3f4e6; border-left: 6px solid #2e8b3d; }
.banner.degraded { background: #fff4dc; border-left: 6px solid #d08a00; }
.banner.failed, .banner.error { background: #fde6e6; border-left: 6px solid #c62828; }
.banner.none { background: #eef0f4; border-left: 6px solid #8a93a3; }
.banner ul { margin: .3rem 0 0; }
table { border-collapse: collapse; font-size: .85rem; margin: .4rem 0 1rem; }
th, td { border: 1px solid #dde1e8; padding: .25rem .5rem; text-align: left; vertical-align: top; }
th { background: #f3f5f8; }
table.data th { cursor: pointer; user-select: none; white-space: nowrap; }
table.data th[data-dir="asc"]::after { content: " \\25B2"; } table.data th[data-dir="desc"]::after { content: " \\25BC"; }
table.data td.num { text-align: right; font-variant-numeric: tabular-nums; }
table.data tr.filters th { background: #fff; cursor: default; padding: .15rem; }
table.data tr.filters input { width: 100%; box-sizing: border-box; font-size: .8rem; }
.tablewrap { max-height: 32rem; overflow: auto; border: 1px solid #dde1e8; }
.tablewrap table { margin: 0; }
.plot { width: 100%; min-height: 360px; }
.facts { display: grid; grid-template-columns: repeat(auto-fill, minmax(300px, 1fr)); gap: .15rem 1.2rem;
         font-size: .85rem; margin: .6rem 0 1rem; }
.fact { border-bottom: 1px dotted #dde1e8; padding: .1rem 0; overflow: hidden; text-overflow: ellipsis; }
.fact .k { color: #555d6b; } .fact .v { font-weight: 600; }
"""

#: sorting (click a header; numbers as numbers, empty cells last) and filtering (one text box per
#: column, every word must occur, case-insensitive; ``>x`` / ``<x`` compare numbers)
_TABLE_JS = """
(function () {
  function key(td) { var v = td.getAttribute('data-v'); return v === null ? td.textContent : v; }
  function num(s) { if (s === '' || s === null) return NaN; var x = Number(s); return x; }
  function match(cell, f) {
    if (!f) return true;
    var m = /^([<>]=?)\\s*(-?[0-9.eE+-]+)$/.exec(f);
    if (m) {
      var x = num(key(cell)), y = Number(m[2]);
      if (isNaN(x)) return false;
      return m[1] === '>' ? x > y : m[1] === '>=' ? x >= y : m[1] === '<' ? x < y : x <= y;
    }
    var text = cell.textContent.toLowerCase();
    return f.toLowerCase().split(/\\s+/).every(function (w) { return text.indexOf(w) >= 0; });
  }
  document.querySelectorAll('table.data').forEach(function (table) {
    var body = table.tBodies[0], heads = table.querySelectorAll('tr.heads th');
    var inputs = table.querySelectorAll('tr.filters input'), count = document.getElementById(table.id + '-count');
    function filter() {
      var shown = 0, fs = Array.prototype.map.call(inputs, function (i) { return i.value.trim(); });
      Array.prototype.forEach.call(body.rows, function (tr) {
        var ok = fs.every(function (f, c) { return match(tr.cells[c], f); });
        tr.style.display = ok ? '' : 'none'; if (ok) shown++;
      });
      if (count) count.textContent = shown + ' of ' + body.rows.length + ' rows shown';
    }
    inputs.forEach(function (i) { i.addEventListener('input', filter); });
    heads.forEach(function (th, c) {
      th.addEventListener('click', function () {
        var dir = th.getAttribute('data-dir') === 'asc' ? 'desc' : 'asc';
        heads.forEach(function (h) { h.removeAttribute('data-dir'); });
        th.setAttribute('data-dir', dir);
        var numeric = th.classList.contains('num'), s = dir === 'asc' ? 1 : -1;
        var rows = Array.prototype.slice.call(body.rows);
        rows.sort(function (a, b) {
          var x = key(a.cells[c]), y = key(b.cells[c]);
          if (numeric) {
            x = num(x); y = num(y);
            if (isNaN(x) && isNaN(y)) return 0; if (isNaN(x)) return 1; if (isNaN(y)) return -1;
            return s * (x - y);
          }
          return s * String(x).localeCompare(String(y), undefined, {numeric: true});
        });
        rows.forEach(function (r) { body.appendChild(r); });
      });
    });
    filter();
  });
})();
"""


def fmt(v: Any, digits: int = 4) -> str:
    """A cell as text: floats to `digits` significant digits, None and non-finite as empty."""
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:.{digits}g}" if math.isfinite(v) else ""
    try:  # numpy scalars
        import numpy as np

        if isinstance(v, np.bool_):
            return "true" if bool(v) else "false"
        if isinstance(v, np.floating):
            return fmt(float(v), digits)
        if isinstance(v, np.integer):
            return str(int(v))
    except ImportError:  # pragma: no cover
        pass
    return str(v)


def _is_num(v: Any) -> bool:
    """A number (bool is not), Python's or numpy's."""
    if isinstance(v, bool) or type(v).__name__ == "bool_":
        return False
    return isinstance(v, int | float) or (type(v).__module__ == "numpy" and hasattr(v, "dtype"))


def _script_safe(text: str) -> str:
    """JSON text that can stand inside a ``<script>`` element (``</`` is written ``<\\/``)."""
    return text.replace("</", "<\\/")


def plotly_js() -> str:
    """The minified plotly.js bundled with the installed ``plotly`` package."""
    from plotly.offline import get_plotlyjs

    return get_plotlyjs()


class Page:
    """The sections of one report page, in order; :meth:`write` makes the file."""

    def __init__(self, title: str):
        self.title = title
        self._parts: list[str] = []
        self._nav: list[tuple[str, str]] = []
        self._figures: list[tuple[str, str]] = []  # (div id, figure JSON)
        self._n = 0

    def _id(self, prefix: str) -> str:
        self._n += 1
        return f"{prefix}-{self._n}"

    def heading(self, text: str, level: int = 2) -> None:
        """A heading; level-2 headings are linked from the page's navigation line."""
        hid = self._id("s")
        if level == 2:
            self._nav.append((hid, text))
        self._parts.append(f'<h{level} id="{hid}">{html.escape(text)}</h{level}>')

    def note(self, text: str) -> None:
        """A paragraph of plain text (escaped)."""
        self._parts.append(f'<p class="note">{html.escape(text)}</p>')

    def banner(self, verdict: str | None, headline: str, reasons: Iterable[str] = ()) -> None:
        """A coloured box: ``ok`` green, ``degraded`` amber, ``failed``/``error`` red, else grey."""
        kind = verdict if verdict in ("ok", "degraded", "failed", "error") else "none"
        items = "".join(f"<li>{html.escape(str(r))}</li>" for r in reasons)
        self._parts.append(
            f'<div class="banner {kind}" id="verdict"><strong>{html.escape(headline)}</strong>'
            + (f"<ul>{items}</ul>" if items else "")
            + "</div>"
        )

    def facts(self, pairs: Sequence[tuple[str, Any]], *, max_chars: int = 90) -> None:
        """Key and value pairs in a compact grid (a long value is cut; hover shows it whole)."""
        cells = []
        for k, v in pairs:
            text = fmt(v)
            short = text if len(text) <= max_chars else text[: max_chars - 1] + "…"
            cells.append(
                f'<div class="fact"><span class="k">{html.escape(k)}</span> '
                f'<span class="v" title="{html.escape(text)}">{html.escape(short) or "–"}</span></div>'
            )
        self._parts.append(f'<div class="facts">{"".join(cells)}</div>')

    def figure(self, fig) -> str:
        """A Plotly figure (a ``plotly.graph_objects.Figure``); its div id."""
        fid = self._id("fig")
        n = len(fig.data)
        self._parts.append(f'<div class="plot" id="{fid}" data-traces="{n}"></div>')
        self._figures.append((fid, fig.to_json()))
        return fid

    def table(self, columns: Sequence[str], rows: Sequence[Sequence[Any]], *, caption: str = "", name: str = "") -> str:
        """A data table one can sort (click a header) and filter (a text box per column); its id.
        `name` becomes its ``data-name`` (what the browser test looks it up by)."""
        tid = self._id("table")
        shown = rows[:MAX_TABLE_ROWS]
        numeric = [any(_is_num(r[c]) for r in shown) and all(r[c] is None or _is_num(r[c]) for r in shown)
                   for c in range(len(columns))]  # fmt: skip
        head = "".join(
            f'<th class="{"num" if numeric[c] else "text"}">{html.escape(col)}</th>' for c, col in enumerate(columns)
        )
        filters = "".join(
            f'<th><input type="search" placeholder="{"&gt;x, &lt;x" if numeric[c] else "filter"}" '
            f'aria-label="filter {html.escape(col)}"></th>'
            for c, col in enumerate(columns)
        )
        body = []
        for r in shown:
            cells = []
            for c, v in enumerate(r):
                text = html.escape(fmt(v))
                if numeric[c]:
                    raw = "" if fmt(v) == "" else repr(float(v))
                    cells.append(f'<td class="num" data-v="{raw}">{text}</td>')
                else:
                    cells.append(f"<td>{text}</td>")
            body.append("<tr>" + "".join(cells) + "</tr>")
        note = f"<p class='note'>{html.escape(caption)}</p>" if caption else ""
        if len(rows) > len(shown):
            note += f"<p class='note'>The first {len(shown)} of {len(rows)} rows.</p>"
        self._parts.append(
            f'{note}<p class="note" id="{tid}-count"></p><div class="tablewrap">'
            f'<table class="data" id="{tid}" data-name="{html.escape(name)}" data-rows="{len(shown)}"><thead><tr class="heads">{head}</tr>'
            f'<tr class="filters">{filters}</tr></thead><tbody>{"".join(body)}</tbody></table></div>'
        )
        return tid

    def plain_table(self, columns: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
        """A small static table."""
        head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
        body = "".join("<tr>" + "".join(f"<td>{html.escape(fmt(v))}</td>" for v in r) + "</tr>" for r in rows)
        self._parts.append(f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")

    def html(self) -> str:
        """The whole page: one self-contained HTML document (plotly.js inside)."""
        nav = " ".join(f'<a href="#{i}">{html.escape(t)}</a>' for i, t in self._nav)
        # figures are drawn after the page is parsed; "</" inside JSON is escaped for the script tag
        figs = ",\n".join(f"[{json.dumps(i, allow_nan=False)}, {_script_safe(j)}]" for i, j in self._figures)
        draw = (
            "var FIGURES = [" + figs + "];\n"
            "window.ftqpReady = Promise.all(FIGURES.map(function (f) { var fig = f[1];"
            " return Plotly.newPlot(f[0], fig.data, fig.layout || {}, {responsive: true, displaylogo: false}); }));"
        )
        return (
            "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\"><title>{html.escape(self.title)}</title>"
            f"<style>{_CSS}</style><script>{plotly_js()}</script></head><body>"
            f"<h1>{html.escape(self.title)}</h1><nav>{nav}</nav>" + "\n".join(self._parts)
            + f"<script>{_TABLE_JS}</script><script>{draw}</script></body></html>\n"
        )  # fmt: skip

    def write(self, path: str | Path) -> Path:
        """Write the page to `path` (beside it first, then renamed: a reader never sees half a file)."""
        path = Path(path)
        tmp = path.parent / f".{path.name}.{os.getpid()}.tmp"
        tmp.write_text(self.html(), encoding="utf-8")
        tmp.replace(path)
        return path


def try_write(writer: Callable[..., Path], *args, **kwargs) -> Path | None:
    """``writer(*args, **kwargs)`` (one of the report writers); its path, or None with a warning in
    the log ``ftqp.report`` when it failed (missing or unreadable files, plotly not installed): a
    report is an extra that must never lose a run's data."""
    try:
        return writer(*args, **kwargs)
    except (OSError, ValueError, KeyError, TypeError, ImportError) as exc:
        log.warning("report.html not written: %s: %s", type(exc).__name__, exc)
        return None


__all__ = ["MAX_TABLE_ROWS", "Page", "fmt", "plotly_js", "try_write"]
