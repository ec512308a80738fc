"""One self-contained HTML page from a run report in Markdown (`cli.build_report`): the
figures are embedded as base64 PNG, so the page opens anywhere without the run folder.

Covers the Markdown the report uses: ATX headings, paragraphs, indented and fenced code
blocks, pipe tables, bullet lists, images ``![alt](file.png)``, links ``[text](file)``
and inline ``code``.
"""

from __future__ import annotations

import base64
import html
import re
from pathlib import Path

_IMAGE = re.compile(r"^!\[([^\]]*)\]\(([^)]+)\)$")
_LINK = re.compile(r"\[([^\]]+)\]\(([^)]+)\)")
_CODE = re.compile(r"`([^`]+)`")
STYLE = ("body{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em}"
         "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:3px 8px}"
         "pre{background:#f4f4f4;padding:.6em;overflow-x:auto}img{max-width:100%}")


def _inline(text: str) -> str:
    """Escaped text with inline code and links."""
    out = html.escape(text)
    out = _CODE.sub(r"<code>\1</code>", out)
    return _LINK.sub(r'<a href="\2">\1</a>', out)


def _image(alt: str, name: str, directory: Path) -> str:
    data = base64.b64encode((directory / name).read_bytes()).decode("ascii")
    return (f'<figure><img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{html.escape(name)}</figcaption></figure>")


def _table(rows: list[str]) -> str:
    cells = [[c.strip() for c in r.strip().strip("|").split("|")] for r in rows]
    head, body = cells[0], [c for c in cells[1:] if not all(set(x) <= set("-:") for x in c)]
    lines = ["<table><tr>" + "".join(f"<th>{_inline(c)}</th>" for c in head) + "</tr>"]
    lines += ["<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>" for r in body]
    return "\n".join(lines) + "</table>"


def to_html(markdown: str, directory: Path) -> str:
    """The HTML page of the report text ``markdown``; image files are read from
    ``directory`` and embedded."""
    lines = markdown.splitlines()
    parts, i = [], 0
    title = next((s[2:] for s in lines if s.startswith("# ")), "report")
    while i < len(lines):
        line = lines[i]
        if line.startswith("```"):
            j = next((k for k in range(i + 1, len(lines)) if lines[k].startswith("```")),
                     len(lines))
            parts.append("<pre>" + html.escape("\n".join(lines[i + 1:j])) + "</pre>")
            i = j + 1
        elif line.startswith("    "):
            j = i
            while j < len(lines) and lines[j].startswith("    "):
                j += 1
            parts.append("<pre>" + html.escape("\n".join(s[4:] for s in lines[i:j]))
                         + "</pre>")
            i = j
        elif line.startswith("|"):
            j = i
            while j < len(lines) and lines[j].startswith("|"):
                j += 1
            parts.append(_table(lines[i:j]))
            i = j
        elif line.startswith("* "):
            j = i
            while j < len(lines) and lines[j].startswith("* "):
                j += 1
            parts.append("<ul>" + "".join(f"<li>{_inline(s[2:])}</li>" for s in lines[i:j])
                         + "</ul>")
            i = j
        elif line.startswith("#"):
            level = len(line) - len(line.lstrip("#"))
            parts.append(f"<h{level}>{_inline(line[level:].strip())}</h{level}>")
            i += 1
        elif _IMAGE.match(line.strip()):
            m = _IMAGE.match(line.strip())
            parts.append(_image(m[1], m[2], directory))
            i += 1
        elif line.strip():
            j = i
            while j < len(lines) and lines[j].strip() and not lines[j].startswith(
                    ("#", "|", "* ", "```", "    ", "![")):
                j += 1
            parts.append("<p>" + _inline(" ".join(lines[i:max(j, i + 1)])) + "</p>")
            i = max(j, i + 1)
        else:
            i += 1
    return ("<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title><style>{STYLE}</style></head><body>\n"
            + "\n".join(parts) + "\n</body></html>\n")


def write(markdown_path: Path) -> Path:
    """Write the page of the report ``markdown_path`` next to it (same stem, .html);
    returns its path."""
    markdown_path = Path(markdown_path)
    out = markdown_path.with_suffix(".html")
    out.write_text(to_html(markdown_path.read_text(), markdown_path.parent))
    return out
