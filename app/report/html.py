"""A self-contained HTML page: tables, notes and PNGs embedded as base64 (opens offline)."""
from __future__ import annotations

import base64
import html
import math
from pathlib import Path

STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1100px; margin: 2em auto; padding: 0 1em; color: #222;
       line-height: 1.45; overflow-wrap: break-word; }
h1 { border-bottom: 2px solid #444; margin-bottom: 0.2em; } h2 { border-bottom: 1px solid #bbb; margin-top: 2em; }
.subtitle { color: #555; margin-top: 0; }
.abstract { background: #f6f8fb; border-left: 4px solid #4a6fa5; padding: 0.6em 1.2em; margin: 1em 0; }
.abstract h2 { border: none; margin: 0.3em 0; font-size: 1.1em; }
.table-wrap { max-width: 100%; overflow-x: auto; margin: 0.8em 0; }
table { border-collapse: collapse; font-size: 0.92em; }
th, td { border: 1px solid #ccc; padding: 3px 8px; text-align: right; vertical-align: top; }
th { background: #f0f0f0; } td:first-child, th:first-child { text-align: left; }
td.text, th.text { text-align: left; }
.missing { background: #fff4e0; border-left: 4px solid #e8a000; padding: 0.5em 1em; }
.ok { color: #070; font-weight: bold; } .fail { color: #b00; font-weight: bold; }
.unjudged { color: #8a5a00; font-weight: bold; } .ok, .fail, .name { white-space: nowrap; }
figure { margin: 1em 0; } figure img, figure video { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #555; }
pre { background: #f6f6f6; padding: 0.5em; white-space: pre-wrap; overflow-wrap: anywhere; }
code { overflow-wrap: anywhere; }
nav { line-height: 1.8; } nav a { margin-right: 1em; white-space: nowrap; }
"""


class Raw(str):
    """Markup that a table cell passes through unescaped (e.g. :func:`verdict`)."""


def esc(text) -> str:
    return html.escape(str(text))


NOISE = 1e-9  # below this a figure is round-off (a true pose's error of 1e-17 deg): shown as zero


def rounded(value: float, digits: int = 2) -> str:
    """``value`` to ``digits`` decimals, or to two significant digits when that would show a real,
    small value as 0.00."""
    if NOISE <= abs(value) < 0.5 * 10 ** -digits:
        return f"{value:.2g}"
    return f"{0.0 if abs(value) < NOISE else value:.{digits}f}"


def fmt(value, digits: int = 2) -> str:
    """Numbers to text for a table cell; None/NaN as an em dash; a short list of numbers as
    comma-separated rounded values."""
    if isinstance(value, Raw):
        return value
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return rounded(value, digits)
    if isinstance(value, (list, tuple)) and all(isinstance(v, (int, float)) for v in value):
        return ", ".join(fmt(v, digits) for v in value)
    return esc(value)


def table(headers: list[str], rows: list[list], digits: int = 2, text_columns: tuple[int, ...] = ()) -> str:
    """A table in a box that scrolls sideways when the page is narrower than the table.
    ``text_columns``: indices of columns of prose, left-aligned (the first always is)."""
    def cls(i):
        return ' class="text"' if i in text_columns else ""
    head = "".join(f"<th{cls(i)}>{esc(h)}</th>" for i, h in enumerate(headers))
    body = "".join("<tr>" + "".join(f"<td{cls(i)}>{fmt(c, digits)}</td>" for i, c in enumerate(row)) + "</tr>"
                   for row in rows)
    return f'<div class="table-wrap"><table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table></div>'


def image(path: Path, caption: str) -> str:
    """The PNG at ``path`` inlined as a data URI."""
    return image_data(path.read_bytes(), caption)


def image_data(png: bytes, caption: str) -> str:
    """PNG bytes inlined as a data URI."""
    data = base64.b64encode(png).decode("ascii")
    return (f'<figure><img alt="{esc(caption)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{esc(caption)}</figcaption></figure>")


def name(text: str) -> Raw:
    """A short name (a variant, a method) kept on one line in a table cell."""
    return Raw(f'<span class="name">{esc(text)}</span>')


def note(text: str) -> str:
    return f"<p>{esc(text)}</p>"


def video(src: str, caption: str, lossless: str | None = None, poster: bytes | None = None) -> str:
    """The run's MP4 at ``src`` (a path relative to the report) in a player, with a link to the
    lossless recording ``lossless`` beside it; ``poster``: JPEG bytes shown before it plays."""
    link = f' Lossless recording: <a href="{esc(lossless)}">{esc(lossless)}</a>.' if lossless else ""
    still = f' poster="data:image/jpeg;base64,{base64.b64encode(poster).decode("ascii")}"' if poster else ""
    return (f'<figure><video controls preload="metadata"{still} src="{esc(src)}"></video>'
            f'<figcaption>{esc(caption)}: <a href="{esc(src)}">{esc(src)}</a>.{link}</figcaption></figure>')


def missing(text: str) -> str:
    return f'<p class="missing">Not available: {esc(text)}</p>'


def verdict(met: bool | None, text: str | None = None) -> Raw:
    """``met`` / ``not met``; ``met`` None with a ``text`` (e.g. "not judged: machine busy ...")."""
    if met is None:
        return Raw(f'<span class="unjudged">{esc(text)}</span>' if text else "—")
    return Raw('<span class="ok">met</span>' if met else '<span class="fail">not met</span>')


def preformatted(text: str) -> str:
    return f"<pre>{esc(text)}</pre>"


def section(anchor: str, title: str, body: str) -> str:
    return f'<section id="{esc(anchor)}"><h2>{esc(title)}</h2>{body}</section>'


def page(title: str, subtitle: str, sections: list[tuple[str, str, str]], abstract: str = "") -> str:
    """``sections`` are ``(anchor, title, body_html)``; a table of contents links them;
    ``abstract`` (HTML) comes first, under the title."""
    nav = "".join(f'<a href="#{esc(a)}">{esc(t)}</a>' for a, t, _ in sections)
    body = "".join(section(a, t, b) for a, t, b in sections)
    return (f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
            f'<meta name="viewport" content="width=device-width, initial-scale=1"><title>{esc(title)}</title>'
            f'<style>{STYLE}</style></head><body><h1>{esc(title)}</h1><p class="subtitle">{esc(subtitle)}</p>'
            f"{abstract}<nav>{nav}</nav>{body}</body></html>\n")
