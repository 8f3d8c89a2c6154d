"""A board page as SVG: user units are millimetres (``viewBox`` = the page in mm), so every
coordinate in the file is the page coordinate itself, written to 0.1 µm."""
from __future__ import annotations

import xml.etree.ElementTree as ET

from arreg.app.board.layout import Cells, Disc, Page, Rect, Text
from arreg.app.board.layout import format_mm as mm


def _hex(rgb) -> str:
    return "#{:02x}{:02x}{:02x}".format(*rgb)


def cells_path(shape: Cells) -> str:
    """``d`` of a tag's cells: one closed rectangle ``M x0 y0 H x1 V y1 H x0 Z`` per run, all the
    same winding, so the nonzero fill is their union (no seams between adjacent cells)."""
    return " ".join(f"M{mm(x)} {mm(y)}H{mm(x + w)}V{mm(y + h)}H{mm(x)}Z" for x, y, w, h in shape.runs())


def svg_bytes(page: Page, title: str = "") -> bytes:
    root = ET.Element("svg", xmlns="http://www.w3.org/2000/svg", version="1.1",
                      width=f"{mm(page.width_mm)}mm", height=f"{mm(page.height_mm)}mm",
                      viewBox=f"0 0 {mm(page.width_mm)} {mm(page.height_mm)}")
    if title:
        ET.SubElement(root, "title").text = title
    for s in page.shapes:
        if isinstance(s, Rect):
            ET.SubElement(root, "rect", {"class": s.role, "x": mm(s.x_mm), "y": mm(s.y_mm), "width": mm(s.w_mm),
                                         "height": mm(s.h_mm), "fill": _hex(s.rgb)})
        elif isinstance(s, Cells):
            ET.SubElement(root, "path", {"class": s.role, "id": f"tag-{s.tag_id}", "d": cells_path(s),
                                         "fill": _hex(s.rgb), "fill-rule": "nonzero"})
        elif isinstance(s, Disc):
            ET.SubElement(root, "circle", {"class": s.role, "cx": mm(s.cx_mm), "cy": mm(s.cy_mm), "r": mm(s.r_mm),
                                           "fill": _hex(s.rgb)})
        elif isinstance(s, Text):
            ET.SubElement(root, "text", {"class": s.role, "x": mm(s.x_mm), "y": mm(s.baseline_mm),
                                         "font-size": mm(s.size_mm), "font-family": "Helvetica, Arial, sans-serif",
                                         "fill": "#000000"}).text = s.text
        else:
            raise TypeError(f"no SVG for {type(s).__name__}")
    ET.indent(root, space=" ")
    return ET.tostring(root, encoding="utf-8", xml_declaration=True) + b"\n"
