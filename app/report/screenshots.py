"""Full-page screenshots of a run's report in headless Chromium (``make screenshots RUN=...``).

``python -m arreg.app.report.screenshots RUN [WIDTH ...]`` writes ``RUN/screenshots/report-<WIDTH>.png``
(900 and 1280 px by default): the report as a reader's browser lays it out, to look at for
tables cut off, text overflowing its box and unreadable plots.

Chromium's ``--screenshot`` captures the window, so the page is first opened once to learn its
height (a copy of the report whose title a script sets to the page's height, read back with
``--dump-dom``), then shot in a window that tall. The flags keep Chromium off the network (a
closed machine: no first-run, sync, component updates or QUIC probes).
"""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

WIDTHS = (900, 1280)
MAX_HEIGHT_PX = 30000  # a taller window is refused by some builds; the report is well below it at 900 px
CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--hide-scrollbars", "--mute-audio")
HEIGHT_SCRIPT = ("<script>addEventListener('load', () => { document.title = 'height=' + "
                 "document.documentElement.scrollHeight; });</script>")


def chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    raise SystemExit("arreg: error: chromium not found (Debian: apt-get install -y chromium)")


def _run(argv: list[str], profile: str) -> str:
    done = subprocess.run([chromium(), *CHROMIUM_FLAGS, f"--user-data-dir={profile}", *argv],
                          capture_output=True, text=True, timeout=300)
    if done.returncode != 0:
        raise SystemExit(f"arreg: error: chromium failed ({done.returncode}): {done.stderr.strip()[-500:]}")
    return done.stdout


def page_height(report: Path, width: int, profile: str) -> int:
    """The report's laid-out height (px) in a window ``width`` wide."""
    probe = report.with_name(".screenshot-probe.html")  # beside the report: its relative links still resolve
    probe.write_text(report.read_text(encoding="utf-8").replace("</body>", HEIGHT_SCRIPT + "</body>", 1),
                     encoding="utf-8")
    try:
        dom = _run([f"--window-size={width},1000", "--virtual-time-budget=5000", "--dump-dom", probe.as_uri()],
                   profile)
    finally:
        probe.unlink()
    found = re.search(r"<title>height=(\d+)</title>", dom)
    return int(found.group(1)) if found else MAX_HEIGHT_PX


def screenshot(report: Path, out: Path, width: int) -> Path:
    """``report`` laid out ``width`` px wide, the whole page (up to :data:`MAX_HEIGHT_PX`), as PNG ``out``."""
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as profile:
        height = min(page_height(report, width, profile), MAX_HEIGHT_PX)
        _run([f"--window-size={width},{height}", "--virtual-time-budget=5000", f"--screenshot={out}",
              report.resolve().as_uri()], profile)
    return out


def main(argv: list[str]) -> int:
    if not argv:
        print("usage: python -m arreg.app.report.screenshots RUN [WIDTH ...]", file=sys.stderr)
        return 2
    run = Path(argv[0])
    report = run / "report.html"
    if not report.is_file():
        print(f"arreg: error: {report}: no report (arreg report {run} writes it)", file=sys.stderr)
        return 2
    for width in [int(w) for w in argv[1:]] or WIDTHS:
        print(screenshot(report, run / "screenshots" / f"report-{width}.png", width))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
