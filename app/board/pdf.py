"""A board page as a one-page PDF, written directly.

Why not a plotting library: the page is filled rectangles, discs and two text lines, and 1:1
is the whole point; writing the operators ourselves keeps every coordinate exactly the
layout's (4 decimals of a mm), uncompressed so tests read the content stream back. One ``cm``
maps the layout's frame (mm, y down) onto PDF points (y up), so the path operands *are* page
millimetres. Each tag is one path of rectangles of one winding, filled once (nonzero): the
union, without the hairline seams separately filled neighbours get from anti-aliasing.
The catalog asks viewers to print without scaling (``/PrintScaling /None``).
"""
from __future__ import annotations

from arreg.app.board.layout import Cells, Disc, Page, Rect, Text
from arreg.app.board.layout import format_mm as mm

PT_PER_MM = 72.0 / 25.4
_KAPPA = 0.5522847498307936  # cubic Bezier quarter circle: radial error < 0.03 % of r


def _rgb(rgb) -> str:
    return " ".join(f"{c / 255:.4f}".rstrip("0").rstrip(".") if c else "0" for c in rgb) + " rg"


def _disc(s: Disc) -> str:
    x, y, r, k = s.cx_mm, s.cy_mm, s.r_mm, _KAPPA * s.r_mm
    pts = [(x + r, y), (x + r, y + k), (x + k, y + r), (x, y + r), (x - k, y + r), (x - r, y + k), (x - r, y),
           (x - r, y - k), (x - k, y - r), (x, y - r), (x + k, y - r), (x + r, y - k), (x + r, y)]
    ops = [f"{mm(pts[0][0])} {mm(pts[0][1])} m"]
    for i in range(1, 13, 3):
        ops.append(" ".join(f"{mm(a)} {mm(b)}" for a, b in pts[i:i + 3]) + " c")
    return "\n".join(ops) + "\nh f"


def _text(s: Text) -> str:
    raw = s.text.encode("latin-1", errors="replace")
    escaped = raw.replace(b"\\", b"\\\\").replace(b"(", b"\\(").replace(b")", b"\\)").decode("latin-1")
    # Tm's -size undoes the page flip for glyphs (upright text)
    return f"0 g BT /F1 1 Tf {mm(s.size_mm)} 0 0 {mm(-s.size_mm)} {mm(s.x_mm)} {mm(s.baseline_mm)} Tm ({escaped}) Tj ET"


def content_stream(page: Page) -> str:
    """The page's operators; the first line is the mm, y-down frame."""
    ops = [f"{PT_PER_MM:.10f} 0 0 {-PT_PER_MM:.10f} 0 {page.height_mm * PT_PER_MM:.10f} cm"]
    for s in page.shapes:
        if isinstance(s, Rect):
            ops.append(f"{_rgb(s.rgb)} {mm(s.x_mm)} {mm(s.y_mm)} {mm(s.w_mm)} {mm(s.h_mm)} re f")
        elif isinstance(s, Cells):
            runs = "\n".join(f"{mm(x)} {mm(y)} {mm(w)} {mm(h)} re" for x, y, w, h in s.runs())
            ops.append(f"% tag {s.tag_id}\n{_rgb(s.rgb)}\n{runs}\nf")
        elif isinstance(s, Disc):
            ops.append(f"{_rgb(s.rgb)}\n{_disc(s)}")
        elif isinstance(s, Text):
            ops.append(_text(s))
        else:
            raise TypeError(f"no PDF for {type(s).__name__}")
    return "\n".join(ops) + "\n"


def pdf_bytes(page: Page, title: str = "") -> bytes:
    stream = content_stream(page).encode("latin-1")
    w, h = page.width_mm * PT_PER_MM, page.height_mm * PT_PER_MM
    info_title = title.encode("latin-1", errors="replace").replace(b"\\", b"\\\\").replace(b"(", b"\\(")
    info_title = info_title.replace(b")", b"\\)")
    objects = [
        b"<< /Type /Catalog /Pages 2 0 R /ViewerPreferences << /PrintScaling /None >> >>",
        b"<< /Type /Pages /Kids [3 0 R] /Count 1 >>",
        (f"<< /Type /Page /Parent 2 0 R /MediaBox [0 0 {w:.4f} {h:.4f}] "
         "/Resources << /Font << /F1 5 0 R >> >> /Contents 4 0 R >>").encode(),
        b"<< /Length %d >>\nstream\n" % len(stream) + stream + b"endstream",
        b"<< /Type /Font /Subtype /Type1 /BaseFont /Helvetica /Encoding /WinAnsiEncoding >>",
        b"<< /Title (" + info_title + b") /Producer (arreg board print) >>",
    ]
    out = bytearray(b"%PDF-1.4\n%\xe2\xe3\xcf\xd3\n")
    offsets = []
    for number, body in enumerate(objects, start=1):
        offsets.append(len(out))
        out += b"%d 0 obj\n" % number + body + b"\nendobj\n"
    xref = len(out)
    out += b"xref\n0 %d\n0000000000 65535 f \n" % (len(objects) + 1)
    out += b"".join(b"%010d 00000 n \n" % o for o in offsets)
    out += b"trailer\n<< /Size %d /Root 1 0 R /Info 6 0 R >>\nstartxref\n%d\n%%%%EOF\n" % (len(objects) + 1, xref)
    return bytes(out)
