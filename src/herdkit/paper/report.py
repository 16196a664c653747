"""``report.md`` and a self-contained ``report.html`` (images embedded as data URIs).

The HTML carries a small script that, once the page has loaded, sets
``document.body.dataset.imagesLoaded`` to the number of images that decoded
(``complete && naturalWidth > 0``) and ``imagesTotal`` to the number of images, so a
headless browser can check that every figure displays.
"""

from __future__ import annotations

import base64
import html
import json
import re
from importlib import resources
from pathlib import Path
from typing import Any

__all__ = ["errata_text", "write_report_md", "write_report_html", "markdown_to_html", "numbers_table_md"]


ERRATA_RESOURCE = "errata.md"
"""The errata: one file, a resource of the package :mod:`herdkit.paper`."""

NUMBERING = ("Figures and results are numbered as in the arXiv version of the paper (LaTeX counters of the "
             "source; sub-figures (a), (b)); each figure gives its LaTeX label.")


def errata_text() -> str:
    """The errata (``herdkit/paper/errata.md``), read as a package resource."""
    return resources.files(__package__).joinpath(ERRATA_RESOURCE).read_text(encoding="utf-8")


def _fmt(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if isinstance(v, dict):
        return ", ".join(f"{k}: {_fmt(x)}" for k, x in v.items())
    return str(v)


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|")


def numbers_table_md(numbers: list[dict]) -> str:
    """The paper-vs-herdkit table in Markdown."""
    rows = ["| id | where | quantity | paper | herdkit | simulated | verdict |", "|---|---|---|---|---|---|---|"]
    for n in numbers:
        n = {k: (_cell(v) if isinstance(v, str) else v) for k, v in n.items()}
        verdict = n["verdict"] + (f" ({n['errata']})" if n.get("errata") and n["verdict"] == "differs" else "")
        paper = n["printed"] if n["kind"] != "formula" else f"{n['printed']} = {_fmt(n['paper'])}"
        rows.append(
            f"| `{n['id']}` | {n['where']} | {n['quantity']} | {paper} | {_fmt(n['herdkit'])} | {_fmt(n['simulated'])} | "
            f"**{verdict}** |"
        )
    return "\n".join(rows)


def _differences_md(numbers: list[dict]) -> str:
    lines = []
    for n in numbers:
        if n["verdict"] == "differs":
            lines.append(f"- `{n['id']}` ({n['where']}): {n['reason']}")
    return "\n".join(lines) if lines else "None."


def _demote(md: str, levels: int = 1) -> str:
    return re.sub(r"^(#+) ", lambda m: "#" * (len(m.group(1)) + levels) + " ", md, flags=re.M)


BEYOND_TEXT = {
    "certified": (
        "The paper's regions of attraction are sampled estimates (a quadratic Lyapunov ellipse checked on points). "
        "herdkit proves them in ball arithmetic (python-flint arb): each ellipse by branch and bound on V̇ < 0, each "
        "polygon by Poincaré–Bendixson (the field points strictly inwards across every edge, one proved stable "
        "equilibrium inside, and a Dulac function whose div(B f) has a proved sign, so no closed orbit). Left: the "
        "circle law of Section 5.4 (k = 1, ω = 1, R = 2) over its exact basin. Middle: the spiral leader of the "
        "worked example (κ = 1), where no quadratic ellipse contains the circle r = κ but a polygon proves that "
        "every start on it converges (B = exp(φ), φ a fitted quartic: div f itself is positive on part of the "
        "disc). Right: a follower once the leader has settled (the circle law at the pursuer's radius R*), over "
        "its exact basin and a brute-force map."),
}
"""The text of each section beyond the paper's figures (by its name)."""


def _report_md(ctx: dict) -> str:
    out = ["# herdkit reproduces Singh & Chakraborty, *Planar Herding of Multiple Evaders with a Single Herder*", ""]
    out.append(f"Made by `{ctx['command']}` with herdkit {ctx['version']} (quality `{ctx['quality']}`) in "
               f"{ctx['seconds']:.0f} s. {NUMBERING}")
    c = ctx["numbers"]["counts"]
    out += ["", f"**Numbers:** {c['reproduced']} reproduced, {c['differs']} differ (details and reasons below; "
            "`numbers.json` has every field).", ""]
    done = [f for f in ctx["figures"] if f["files"]]
    missing = [f for f in ctx["figures"] if not f["files"]]
    out.append(f"**Figures:** {len(done)} reproduced" + (f"; not reproduced: {', '.join(f['name'] for f in missing)}."
                                                      if missing else "."))
    out += ["", "## The paper's numbers", "", numbers_table_md(ctx["numbers"]["numbers"]), "",
            "### Where they differ", "", _differences_md(ctx["numbers"]["numbers"]), ""]
    out += ["## Figures", ""]
    for f in ctx["figures"]:
        out += [f"### {f['title']}", "", f"Paper label `{f['label']}`. Caption: *{f['caption']}*", ""]
        if f["files"]:
            out += [f"![{f['name']}]({f['files']['png']})", "", f"Files: `{f['files']['png']}`, `{f['files']['svg']}` "
                    f"({f['seconds']:.1f} s).", ""]
            if "gif" in f["files"]:
                out += [f"Animation of this run (inertial frame, trails, limit circles): ![{f['name']} animation]"
                        f"({f['files']['gif']})", ""]
            if f["values"]:
                out += ["Our numbers:", ""] + [f"- {k}: {_fmt(v)}" for k, v in f["values"].items()] + [""]
        else:
            out += [f"**Not reproduced:** {f['missing']}", ""]
        related = [n["id"] for n in ctx["numbers"]["numbers"] if f["name"] in n["figures"]]
        if related:
            out += ["Paper numbers: " + ", ".join(f"`{r}`" for r in related) + ".", ""]
        for note in f["notes"]:
            out += [f"- {note}"]
        out.append("")
    for b in ctx.get("beyond", []):
        out += [f"## {b['title']}", "", BEYOND_TEXT[b["name"]], ""]
        if b["files"]:
            out += [f"![{b['name']}]({b['files']['png']})", "", f"Files: `{b['files']['png']}`, `{b['files']['svg']}` "
                    f"({b['seconds']:.1f} s). Certificates: " + ", ".join(f"`{c}`" for c in b["certificates"].values())
                    + " (re-verify one with `herdkit certify --check FILE`).", ""]
            out += ["Our numbers:", ""] + [f"- {k}: {_fmt(v)}" for k, v in b["values"].items()] + [""]
        else:
            out += [f"**Not computed:** {b['missing']}", ""]
    out += ["## Errata", "", _demote(ctx["errata"], 2)]
    return "\n".join(out) + "\n"


def write_report_md(path: Path, ctx: dict) -> None:
    path.write_text(_report_md(ctx), encoding="utf-8")


# ----------------------------------------------------------------------- HTML

def _inline(text: str) -> str:
    t = html.escape(text, quote=False)
    t = re.sub(r"`([^`]+)`", r"<code>\1</code>", t)
    t = re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", t)
    t = re.sub(r"(?<![\w*])\*([^*\s][^*]*)\*(?![\w*])", r"<em>\1</em>", t)
    return t


def markdown_to_html(md: str) -> str:
    """A small Markdown subset (headings, paragraphs, lists, tables, code blocks, inline code/bold/italic)."""
    lines = md.splitlines()
    out: list[str] = []
    i = 0
    para: list[str] = []

    def flush():
        if para:
            out.append("<p>" + _inline(" ".join(para)) + "</p>")
            para.clear()

    while i < len(lines):
        line = lines[i]
        if line.startswith("```"):
            flush()
            j = i + 1
            block = []
            while j < len(lines) and not lines[j].startswith("```"):
                block.append(lines[j])
                j += 1
            out.append("<pre><code>" + html.escape("\n".join(block)) + "</code></pre>")
            i = j + 1
            continue
        if line.startswith("    ") and not para:
            block = []
            while i < len(lines) and (lines[i].startswith("    ") or not lines[i].strip()):
                block.append(lines[i][4:])
                i += 1
            out.append("<pre><code>" + html.escape("\n".join(block).rstrip()) + "</code></pre>")
            continue
        m = re.match(r"^(#{1,6}) (.*)$", line)
        if m:
            flush()
            n = len(m.group(1))
            out.append(f"<h{n}>{_inline(m.group(2))}</h{n}>")
            i += 1
            continue
        if line.startswith("|"):
            flush()
            rows = []
            while i < len(lines) and lines[i].startswith("|"):
                rows.append([c.strip() for c in lines[i].strip().strip("|").split("|")])
                i += 1
            body = [r for r in rows if not all(re.fullmatch(r":?-+:?", c) for c in r)]
            if body:
                head, rest = body[0], body[1:]
                out.append("<table><thead><tr>" + "".join(f"<th>{_inline(c)}</th>" for c in head) + "</tr></thead><tbody>")
                for r in rest:
                    out.append("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>")
                out.append("</tbody></table>")
            continue
        if re.match(r"^\s*[-*] ", line):
            flush()
            out.append("<ul>")
            while i < len(lines) and (re.match(r"^\s*[-*] ", lines[i]) or (lines[i].startswith("  ") and lines[i].strip())):
                item = re.sub(r"^\s*[-*] ", "", lines[i])
                i += 1
                while i < len(lines) and lines[i].startswith("  ") and lines[i].strip() and not re.match(r"^\s*[-*] ", lines[i]):
                    item += " " + lines[i].strip()
                    i += 1
                out.append(f"<li>{_inline(item)}</li>")
            out.append("</ul>")
            continue
        if not line.strip():
            flush()
        else:
            para.append(line.strip())
        i += 1
    flush()
    return "\n".join(out)


_CSS = """
body { font-family: system-ui, sans-serif; max-width: 1250px; margin: 2em auto; padding: 0 1em; line-height: 1.45; color: #222; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.88em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.5em; vertical-align: top; }
th { background: #f3f3f3; }
table.numbers td:nth-child(1) { white-space: nowrap; }
tr.reason td { border-top: none; font-size: 0.9em; color: #555; }
td.reproduced { color: #1a7f37; font-weight: bold; } td.differs { color: #b35900; font-weight: bold; }
figure { margin: 1.5em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.92em; color: #444; }
.missing { background: #fff4e5; border-left: 4px solid #f0a030; padding: 0.5em 1em; }
code { background: #f5f5f5; padding: 0 0.2em; } pre { background: #f5f5f5; padding: 0.6em; overflow-x: auto; }
section.errata { border-top: 2px solid #999; margin-top: 2em; }
"""

_SCRIPT = """
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var ok = imgs.filter(function (im) { return im.complete && im.naturalWidth > 0; }).length;
  document.body.dataset.imagesLoaded = String(ok);
  document.body.dataset.imagesTotal = String(imgs.length);
});
"""


def _numbers_table_html(numbers: list[dict]) -> str:
    e = html.escape
    rows = ["<table class=\"numbers\"><thead><tr><th>id</th><th>where</th><th>quantity</th><th>paper</th><th>herdkit</th>"
            "<th>simulated</th><th>difference</th><th>verdict</th></tr></thead><tbody>"]
    for n in numbers:
        paper = n["printed"] if n["kind"] != "formula" else f"{n['printed']} = {_fmt(n['paper'])}"
        errata = f" ({n['errata']})" if n.get("errata") else ""
        cells = (n["id"], n["where"], n["quantity"], paper, _fmt(n["herdkit"]), _fmt(n["simulated"]), _fmt(n["difference"]))
        rows.append("<tr>" + "".join(f"<td>{e(str(x))}</td>" for x in cells)
                    + f"<td class=\"{n['verdict']}\">{e(n['verdict'] + errata)}</td></tr>")
        if n["reason"]:
            rows.append(f"<tr class=\"reason\"><td></td><td colspan=\"7\">{e(n['reason'])}</td></tr>")
    rows.append("</tbody></table>")
    return "\n".join(rows)


def write_report_html(path: Path, ctx: dict, root: Path) -> None:
    """Write ``report.html`` with every PNG of ``ctx['figures']`` (relative to ``root``) embedded."""
    e = html.escape
    c = ctx["numbers"]["counts"]
    parts = [
        "<!DOCTYPE html>", "<html lang=\"en\"><head><meta charset=\"utf-8\">",
        "<title>herdkit: reproduction of Planar Herding of Multiple Evaders with a Single Herder</title>",
        f"<style>{_CSS}</style>", f"<script>{_SCRIPT}</script>", "</head><body>",
        "<h1>herdkit reproduces <em>Planar Herding of Multiple Evaders with a Single Herder</em></h1>",
        f"<p>Made by <code>{e(ctx['command'])}</code> with herdkit {e(ctx['version'])} (quality <code>{e(ctx['quality'])}</code>) "
        f"in {ctx['seconds']:.0f} s. {e(NUMBERING)}</p>",
        f"<p><strong>Numbers:</strong> {c['reproduced']} reproduced, {c['differs']} differ.</p>",
        "<h2>The paper's numbers</h2>", _numbers_table_html(ctx["numbers"]["numbers"]), "<h2>Figures</h2>",
    ]
    for f in ctx["figures"]:
        parts.append(f"<section id=\"{e(f['name'])}\"><h3>{e(f['title'])}</h3>")
        if f["files"]:
            data = base64.b64encode((root / f["files"]["png"]).read_bytes()).decode("ascii")
            parts.append(f"<figure><img alt=\"{e(f['name'])}\" src=\"data:image/png;base64,{data}\">"
                         f"<figcaption>Paper (label <code>{e(f['label'])}</code>): <em>{e(f['caption'])}</em></figcaption></figure>")
            if "gif" in f["files"]:
                gif = base64.b64encode((root / f["files"]["gif"]).read_bytes()).decode("ascii")
                parts.append(f"<figure><img alt=\"{e(f['name'])} animation\" src=\"data:image/gif;base64,{gif}\">"
                             "<figcaption>Animation of this run: inertial frame, trails, limit circles.</figcaption></figure>")
            if f["values"]:
                parts.append("<p>Our numbers:</p><ul>" + "".join(f"<li>{e(k)}: {e(_fmt(v))}</li>" for k, v in f["values"].items())
                             + "</ul>")
        else:
            parts.append(f"<p>Paper (label <code>{e(f['label'])}</code>): <em>{e(f['caption'])}</em></p>"
                         f"<p class=\"missing\"><strong>Not reproduced:</strong> {e(f['missing'])}</p>")
        if f["notes"]:
            parts.append("<ul>" + "".join(f"<li>{e(n)}</li>" for n in f["notes"]) + "</ul>")
        parts.append("</section>")
    for b in ctx.get("beyond", []):
        parts.append(f"<section id=\"{e(b['name'])}\"><h2>{e(b['title'])}</h2><p>{e(BEYOND_TEXT[b['name']])}</p>")
        if b["files"]:
            data = base64.b64encode((root / b["files"]["png"]).read_bytes()).decode("ascii")
            parts.append(f"<figure><img alt=\"{e(b['name'])}\" src=\"data:image/png;base64,{data}\">"
                         f"<figcaption>Certified sets (blue: polygons, red: ellipses) over the exact basins; "
                         f"certificates: {', '.join(e(c) for c in b['certificates'].values())} (re-verify one with "
                         f"<code>herdkit certify --check FILE</code>).</figcaption></figure>")
            parts.append("<p>Our numbers:</p><ul>" + "".join(f"<li>{e(k)}: {e(_fmt(v))}</li>" for k, v in b["values"].items())
                         + "</ul>")
        else:
            parts.append(f"<p class=\"missing\"><strong>Not computed:</strong> {e(b['missing'])}</p>")
        parts.append("</section>")
    parts += ["<section class=\"errata\"><h2>Errata</h2>", markdown_to_html(_demote(ctx["errata"], 1)),
              "</section>", f"<script type=\"application/json\" id=\"numbers\">{json.dumps(ctx['numbers']['counts'])}</script>",
              "</body></html>"]
    path.write_text("\n".join(parts) + "\n", encoding="utf-8")
