"""A self-contained HTML page: tables, notes and PNGs embedded as base64 (opens offline)."""
from __future__ import annotations

import base64
import html
import math
from pathlib import Path

STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1150px; margin: 2em auto; padding: 0 1em; color: #222; }
h1 { border-bottom: 2px solid #444; } h2 { border-bottom: 1px solid #bbb; margin-top: 2em; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.92em; }
th, td { border: 1px solid #ccc; padding: 3px 8px; text-align: right; } th { background: #f0f0f0; }
td:first-child, th:first-child { text-align: left; }
.missing { background: #fff4e0; border-left: 4px solid #e8a000; padding: 0.5em 1em; }
.ok { color: #070; font-weight: bold; } .fail { color: #b00; font-weight: bold; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #555; } pre { background: #f6f6f6; padding: 0.5em; overflow-x: auto; }
nav a { margin-right: 1em; }
"""


class Raw(str):
    """Markup that a table cell passes through unescaped (e.g. :func:`verdict`)."""


def esc(text) -> str:
    return html.escape(str(text))


def fmt(value, digits: int = 2) -> str:
    """Numbers to text for a table cell; None/NaN as an em dash."""
    if isinstance(value, Raw):
        return value
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return esc(value)


def table(headers: list[str], rows: list[list], digits: int = 2) -> str:
    head = "".join(f"<th>{esc(h)}</th>" for h in headers)
    body = "".join("<tr>" + "".join(f"<td>{fmt(c, digits)}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def image(path: Path, caption: str) -> str:
    """The PNG at ``path`` inlined as a data URI."""
    return image_data(path.read_bytes(), caption)


def image_data(png: bytes, caption: str) -> str:
    """PNG bytes inlined as a data URI."""
    data = base64.b64encode(png).decode("ascii")
    return (f'<figure><img alt="{esc(caption)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{esc(caption)}</figcaption></figure>")


def note(text: str) -> str:
    return f"<p>{esc(text)}</p>"


def missing(text: str) -> str:
    return f'<p class="missing">Not available: {esc(text)}</p>'


def verdict(met: bool | None) -> Raw:
    if met is None:
        return Raw("—")
    return Raw('<span class="ok">met</span>' if met else '<span class="fail">not met</span>')


def preformatted(text: str) -> str:
    return f"<pre>{esc(text)}</pre>"


def section(anchor: str, title: str, body: str) -> str:
    return f'<section id="{esc(anchor)}"><h2>{esc(title)}</h2>{body}</section>'


def page(title: str, subtitle: str, sections: list[tuple[str, str, str]]) -> str:
    """``sections`` are ``(anchor, title, body_html)``; a table of contents links them."""
    nav = "".join(f'<a href="#{esc(a)}">{esc(t)}</a>' for a, t, _ in sections)
    body = "".join(section(a, t, b) for a, t, b in sections)
    return (f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>{esc(title)}</title>'
            f"<style>{STYLE}</style></head><body><h1>{esc(title)}</h1><p>{esc(subtitle)}</p>"
            f"<nav>{nav}</nav>{body}</body></html>\n")
