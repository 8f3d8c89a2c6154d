"""``arreg board print``: the calibration board at 1:1 scale (PDF, SVG or PNG).

The work is :func:`arreg.app.board.printing.print_board`'s; this module parses, calls and prints.
"""
from __future__ import annotations

import json

from arreg.app.commands.arg_types import count, real
from arreg.app.commands.outputs import output_file

# arreg.app.board.layout.PAPERS_MM's names and arreg.app.board.printing.DPI_RANGE, here so that
# --help and a wrong value cost no numpy (tests/app/commands/test_board.py keeps them equal)
PAPER_NAMES = ("a4", "a3", "letter", "tabloid")
DPI_RANGE = (50, 1200)
MAX_MARGIN_MM = 1000.0  # a metre of margin is past any paper; more only makes an unprintable page


def configure(top) -> None:
    top.description = "The calibration board (fixture TOML) printed at exact scale."
    sub = top.add_subparsers(dest="board_command", metavar="ACTION", required=True)
    p = sub.add_parser(
        "print", help="write the board at 1:1 as PDF, SVG or PNG",
        description="Tags, quiet zones, grid and circles exactly where the fixture TOML puts them, a 100 mm "
                    "scale bar and a caption (fixture name, sha256, 'print at 100 %') on the margin. The "
                    "format follows the extension: .pdf and .svg are vector, .png is raster at --dpi with "
                    "its physical size stored. Print at 100 % (no 'fit to page') and measure the scale bar.")
    p.add_argument("--fixture", help="fixture TOML (default assets/fixtures/board.toml)")
    p.add_argument("-o", "--output", required=True, help="file to write: .pdf, .svg or .png")
    p.add_argument("--paper", choices=PAPER_NAMES,
                   help="centre the board on this paper (portrait, or landscape when only that fits); "
                        "refused when the board does not fit. Default: a page to measure")
    p.add_argument("--dpi", type=count(*DPI_RANGE), default=300,
                   help=f"PNG resolution, dots per inch, {DPI_RANGE[0]}..{DPI_RANGE[1]} (default %(default)s)")
    p.add_argument("--margin", type=real(0.0, MAX_MARGIN_MM), default=None, metavar="MM",
                   help="margin around board and scale bar, mm (default 15 on a page to measure; "
                        "with --paper the least clearance, default 5)")
    p.add_argument("--json", action="store_true", help="print what was written as JSON on stdout")
    p.set_defaults(func=_print)


def _print(args) -> int:
    output_file(args.output)  # before the fixture is read or a page painted
    from arreg.app.board.printing import print_board
    from arreg.tracking.resources import ASSETS_DIR

    fixture = args.fixture or ASSETS_DIR / "fixtures" / "board.toml"
    written = print_board(fixture, args.output, paper=args.paper, dpi=args.dpi, margin_mm=args.margin,
                          show_progress=True)
    print(json.dumps(written.to_json(), indent=2) if args.json else written.line())
    return 0
