"""The report of a reproduction: ``report.md`` and a self-contained ``report.html``.

Both hold the same content: a summary of the verdicts, the validation table (the notes of
explained differences below it), the virtual experiment, the figures section by section with
their files, the panels not yet available and why, the environment and the time each section
took. The HTML embeds every PNG as base64, so the one file can be mailed or opened anywhere;
``report.json`` holds the rows and timings for machines (CI).
"""

from __future__ import annotations

import base64
import dataclasses
import html
import json
import pathlib

from jaxdeploy.apps.reproduce._common import VERDICTS
from jaxdeploy.jsonio import to_jsonable, with_schema, write_atomic

__all__ = ["counts", "markdown", "html_report", "as_json", "write"]

_MARK = {"pass": "pass", "fail": "**FAIL**", "explained": "explained difference"}


def counts(rows) -> dict:
    """``{verdict: number of rows}`` for every verdict of :data:`VERDICTS`."""
    return {v: sum(r.verdict == v for r in rows) for v in VERDICTS}


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _notes(rows):
    """Rows with an explanation, numbered in table order: ``{row index: note number}``."""
    out, k = {}, 0
    for i, r in enumerate(rows):
        if r.explanation:
            k += 1
            out[i] = k
    return out


def markdown(rep: dict) -> str:
    rows = rep["rows"]
    c = counts(rows)
    notes = _notes(rows)
    mode = "quick (reduced resolution)" if rep["quick"] else "full"
    lines = ["# jaxdeploy reproduces Jones et al., PRL 130, 128201 (2023)", "",
             f"Run: `jaxdeploy reproduce --out {rep['out']}{' --quick' if rep['quick'] else ''}` ({mode}), "
             f"{rep['seconds']:.1f} s in all.", "",
             f"**Validation: {c['pass']} pass, {c['explained']} explained differences, {c['fail']} fail** "
             f"(of {len(rows)} rows).", "", "## Validation table", "",
             "| # | claim | source | model | tolerance | verdict |", "|---:|---|---|---|---|---|"]
    for i, r in enumerate(rows):
        note = f" [note {notes[i]}]" if i in notes else ""
        lines.append(f"| {i + 1} | {_cell(r.claim)} | {_cell(r.source)} | {_cell(r.value)} | {_cell(r.tolerance)} | "
                     f"{_MARK[r.verdict]}{note} |")
    if notes:
        lines += ["", "### Notes", ""]
        for i, k in notes.items():
            lines.append(f"{k}. (row {i + 1}, {rows[i].verdict}) {rows[i].explanation}")
    for e in rep["sections"]:
        if e["key"] == "experiment" and (e["text"] or e["figures"]):
            lines += ["", "## Virtual experiment", "", e["text"]]
            lines += [f"![{cap}]({png})" for png, cap in e["figures"]]
    lines += ["", "## Figures", ""]  # the experiment's figure is in its own section above
    for e in rep["sections"]:
        if not e["figures"] and not e["error"]:
            continue
        lines += [f"### {e['title']} ({e['panels']})", ""]
        if e["error"]:
            lines += ["Section failed:", "", "```", e["error"], "```", ""]
        for png, cap in ([] if e["key"] == "experiment" else e["figures"]):  # shown above already
            lines += [f"![{cap}]({png})", "", f"*{cap}*", ""]
        if e["files"]:
            lines += ["Files: " + ", ".join(f"[{f}]({f})" for f in e["files"]), ""]
    missing = [e for e in rep["sections"] if e["missing"]]
    lines += ["## Missing panels", ""]
    lines += [f"- {e['panels']} ({e['title']}): {e['missing']}" for e in missing] or ["None."]
    lines += ["", "## Environment", "", "| | |", "|---|---|"]
    lines += [f"| {k} | {_cell(v)} |" for k, v in rep["environment"].items()]
    lines += ["", "## Time per section", "", "| section | panels | seconds |", "|---|---|---:|"]
    for e in rep["sections"]:
        t = "missing" if e["missing"] else f"{e['seconds']:.1f}"
        lines.append(f"| {e['key']} | {_cell(e['panels'])} | {t} |")
    lines += [f"| total | | {rep['seconds']:.1f} |", "",
              "Timings include compilation (the command line keeps JAX's persistent compilation cache: a second run "
              "is faster); on a shared machine they are noisy.", ""]
    return "\n".join(lines)


def _img(out: pathlib.Path, png: str, cap: str) -> str:
    data = base64.b64encode((out / png).read_bytes()).decode("ascii")
    return (f'<figure><img alt="{html.escape(cap)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{html.escape(cap)}</figcaption></figure>")


def _md_inline(text: str) -> str:
    """Escape, then render the two markdown marks the section texts use: ``**bold**`` and tables."""
    import re

    lines, out, table = text.split("\n"), [], []

    def flush():
        if table:
            body = [r for r in table if not re.fullmatch(r"\|[-:| ]+\|", r)]
            cells = [[html.escape(c.strip()) for c in r.strip("|").split("|")] for r in body]
            head = "".join(f"<th>{c}</th>" for c in cells[0])
            rest = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in cells[1:])
            out.append(f"<table><tr>{head}</tr>{rest}</table>")
            table.clear()

    for line in lines:
        if line.startswith("|"):
            table.append(line)
            continue
        flush()
        if line.strip():
            out.append("<p>" + re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", html.escape(line)) + "</p>")
    flush()
    return "\n".join(out)


_CSS = """body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:0.9em}td,th{border:1px solid #ccc;padding:4px 6px;
vertical-align:top;text-align:left}th{background:#f3f3f3}.pass{color:#176f2c}.fail{color:#b00020;font-weight:bold}
.explained{color:#8a5a00}figure{margin:1em 0}img{max-width:100%}figcaption{font-style:italic;font-size:0.9em}
pre{background:#f6f6f6;padding:0.5em;overflow:auto}"""


def html_report(rep: dict, out: pathlib.Path) -> str:
    rows = rep["rows"]
    c = counts(rows)
    notes = _notes(rows)
    e_ = html.escape
    mode = "quick (reduced resolution)" if rep["quick"] else "full"
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>jaxdeploy reproduce</title>"
             f"<style>{_CSS}</style></head><body>",
             "<h1>jaxdeploy reproduces Jones et al., PRL 130, 128201 (2023)</h1>",
             f"<p>Run: <code>jaxdeploy reproduce --out {e_(rep['out'])}{' --quick' if rep['quick'] else ''}</code> "
             f"({mode}), {rep['seconds']:.1f} s in all.</p>",
             f"<p><b>Validation: {c['pass']} pass, {c['explained']} explained differences, {c['fail']} fail</b> "
             f"(of {len(rows)} rows).</p>", "<h2>Validation table</h2>",
             "<table><tr><th>#</th><th>claim</th><th>source</th><th>model</th><th>tolerance</th><th>verdict</th></tr>"]
    for i, r in enumerate(rows):
        note = f" [note {notes[i]}]" if i in notes else ""
        label = {"pass": "pass", "fail": "FAIL", "explained": "explained difference"}[r.verdict]
        parts.append(f"<tr><td>{i + 1}</td><td>{e_(r.claim)}</td><td>{e_(r.source)}</td><td>{e_(r.value)}</td>"
                     f"<td>{e_(r.tolerance)}</td><td class='{r.verdict}'>{label}{note}</td></tr>")
    parts.append("</table>")
    if notes:
        parts.append("<h3>Notes</h3><ol>" + "".join(
            f"<li>(row {i + 1}, {rows[i].verdict}) {e_(rows[i].explanation)}</li>" for i in notes) + "</ol>")
    for e in rep["sections"]:
        if e["key"] == "experiment" and (e["text"] or e["figures"]):
            parts += ["<h2>Virtual experiment</h2>", _md_inline(e["text"])]
            parts += [_img(out, png, cap) for png, cap in e["figures"]]
    parts.append("<h2>Figures</h2>")
    for e in rep["sections"]:
        if not e["figures"] and not e["error"]:
            continue
        parts.append(f"<h3>{e_(e['title'])} ({e_(e['panels'])})</h3>")
        if e["error"]:
            parts.append(f"<p class='fail'>Section failed:</p><pre>{e_(e['error'])}</pre>")
        parts += [_img(out, png, cap) for png, cap in ([] if e["key"] == "experiment" else e["figures"])]
        if e["files"]:
            parts.append("<p>Files: " + ", ".join(f"<a href='{e_(f)}'>{e_(f)}</a>" for f in e["files"]) + "</p>")
    missing = [e for e in rep["sections"] if e["missing"]]
    parts.append("<h2>Missing panels</h2><ul>" + ("".join(
        f"<li>{e_(e['panels'])} ({e_(e['title'])}): {e_(e['missing'])}</li>" for e in missing) or "<li>None.</li>")
        + "</ul>")
    parts.append("<h2>Environment</h2><table>" + "".join(
        f"<tr><td>{e_(k)}</td><td>{e_(str(v))}</td></tr>" for k, v in rep["environment"].items()) + "</table>")
    parts.append("<h2>Time per section</h2><table><tr><th>section</th><th>panels</th><th>seconds</th></tr>" + "".join(
        f"<tr><td>{e_(e['key'])}</td><td>{e_(e['panels'])}</td><td>"
        f"{'missing' if e['missing'] else format(e['seconds'], '.1f')}</td></tr>" for e in rep["sections"])
        + f"<tr><td>total</td><td></td><td>{rep['seconds']:.1f}</td></tr></table>"
        "<p>Timings include compilation (the command line keeps JAX's persistent compilation cache: a second run is "
        "faster); on a shared machine they are noisy.</p></body></html>")
    return "\n".join(parts)


def as_json(rep: dict) -> dict:
    """The report's content as plain JSON types (rows as dicts; figures by file name)."""
    rows = [dataclasses.asdict(r) for r in rep["rows"]]
    sections = [{k: (e[k] if k != "rows" else [dataclasses.asdict(r) for r in e[k]]) for k in
                 ("key", "title", "panels", "seconds", "files", "missing", "error", "rows")} for e in rep["sections"]]
    return with_schema("reproduce.report", dict(quick=rep["quick"], seconds=rep["seconds"], counts=counts(rep["rows"]), rows=rows, sections=sections,
                environment=rep["environment"]))


def write(rep: dict, out) -> list:
    """Write ``report.md``, ``report.html`` and ``report.json`` (the same content for machines)
    into ``out``; return their names."""
    out = pathlib.Path(out)
    write_atomic(out / "report.md", markdown(rep))
    write_atomic(out / "report.html", html_report(rep, out))
    write_atomic(out / "report.json", json.dumps(to_jsonable(as_json(rep)), indent=1, allow_nan=False))
    return ["report.md", "report.html", "report.json"]
