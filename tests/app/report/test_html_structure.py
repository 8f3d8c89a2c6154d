"""The report reads as a publication: an abstract first, every table in a box that scrolls, no raw
JSON or dicts in the prose, rounded numbers, the recording in a player. (What it looks like in a
browser: ``make screenshots RUN=...``.)"""
from __future__ import annotations

import json
import re
from html.parser import HTMLParser

import pytest

from arreg.app.report.build import build_report
from arreg.app.report.layout import RunLayout
from tests.app.report.conftest import write_fake_pipeline

DECIMAL = re.compile(r"\d+\.\d+")
MAX_SIGNIFICANT = 6  # a figure shown with more digits than this is unrounded (17 digits is a float's repr)


def unrounded(text: str) -> list[str]:
    """Decimal numbers in ``text`` with more than :data:`MAX_SIGNIFICANT` significant digits."""
    return [n for n in DECIMAL.findall(text) if len(n.replace(".", "").lstrip("0")) > MAX_SIGNIFICANT]


class Page(HTMLParser):
    """Tables and whether each sits in a ``table-wrap`` box; the text of paragraphs and cells."""

    def __init__(self):
        super().__init__()
        self.stack, self.tables, self.prose, self.videos, self.links = [], [], [], [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table":
            self.tables.append(bool(self.stack) and self.stack[-1] == ("div", "table-wrap"))
        if tag == "video":
            self.videos.append(a)
        if tag == "a":
            self.links.append(a.get("href"))
        if tag not in ("img", "meta", "br", "source"):
            self.stack.append((tag, a.get("class")))

    def handle_endtag(self, tag):
        while self.stack:
            if self.stack.pop()[0] == tag:
                break

    def handle_data(self, data):
        if any(t in ("p", "td", "th", "figcaption") for t, _ in self.stack) and not any(
                t in ("code", "pre") for t, _ in self.stack):
            self.prose.append(data)


@pytest.fixture
def pipeline_run(tmp_path) -> RunLayout:
    """A run with only the pipeline's files, a recording, a throughput step on a busy machine and demo.json."""
    layout = RunLayout.at(tmp_path / "run")
    summary = write_fake_pipeline(layout)
    summary["files"] = {"comparison.mp4": "x", "comparison.mkv": "y"}
    summary["recording"] = {"lossless": "raw+vision"}
    layout.registration_json.write_text(json.dumps(summary))
    (layout.pipeline / "comparison.mp4").write_bytes(b"\0")
    (layout.pipeline / "comparison.mkv").write_bytes(b"\0")
    layout.throughput.mkdir()
    layout.throughput.joinpath("registration.json").write_text(json.dumps(
        {"variants": {"lut+vision": summary["variants"]["lut+vision"]}, "fps": 45.123456789,
         "realtime_ratio": 1.504115226, "latency_ms": 12.3456789, "timing_ms": {"total": 22.16123456}}))
    load = {"cores": 2, "own_processes": 1, "load_before": [3.5, 2.0, 1.0], "load_after": [3.61, 2.1, 1.0],
            "load_1min": 3.61, "busy": True}
    layout.throughput_load_json.write_text(json.dumps({**load, "attempts": [load, load]}))
    layout.demo_json.write_text(json.dumps({
        "config": {"lab": "unc-lab", "size": [640, 480], "seed": 1, "fixture": None},
        "seeds": {"collect": 1}, "started_utc": "2026-12-24 01:00 UTC",
        "machine": {"cpu": "Test CPU", "cores": 2, "platform": "Linux", "load_at_start": [0.5, 0.4, 0.3]},
        "times_s": {"collect": 5.123456789}, "notes": {"camera": "the head rig"}}))
    return layout


def test_report_is_a_publication_that_fits_its_box(pipeline_run):
    report = build_report(pipeline_run.root)
    page = report.html_path.read_text()
    parsed = Page()
    parsed.feed(page)
    # the abstract first: date, machine and load of the run, before the table of contents
    abstract = page[page.index('<div class="abstract">'):page.index("<nav>")]
    assert "2026-12-24 01:00 UTC" in abstract and "Test CPU" in abstract and "3.61" in abstract
    # every table scrolls inside its box instead of widening the page
    assert parsed.tables and all(parsed.tables)
    prose = " ".join(parsed.prose)
    assert "{" not in prose and "}" not in prose  # no dicts or JSON in the text
    assert not unrounded(prose), unrounded(prose)
    assert "<pre>" not in page.split('id="provenance"')[1]  # the configuration is a table, not a JSON dump
    # the recording in a player, the lossless file linked
    assert [v.get("src") for v in parsed.videos] == ["pipeline/comparison.mp4"]
    assert "pipeline/comparison.mkv" in parsed.links
    # the two speeds and the two medians are told apart
    assert "is not the live path's speed" in prose and "pooled" in prose and "per frame" in prose
    # a busy machine: the real-time target is not judged, and says the load
    target = report.metrics["targets"]["pipeline_realtime_ratio"]
    assert target["met"] is None and target["verdict"] == "not judged: machine busy (load 3.61 on 2 cores)"
    assert target["load"] == 3.61 and "not judged: machine busy (load 3.61 on 2 cores)" in page
    assert report.metrics["pipeline"]["throughput"]["lut+vision"]["load"]["load_before"] == [3.5, 2.0, 1.0]
    assert "not judged: machine busy" in "\n".join(report.lines())


def test_no_recording_is_no_player(pipeline_run):
    for name in ("comparison.mp4", "comparison.mkv"):
        (pipeline_run.pipeline / name).unlink()
    page = build_report(pipeline_run.root).html_path.read_text()
    assert "<video" not in page and "Not available: no pipeline/comparison.mp4" in page
