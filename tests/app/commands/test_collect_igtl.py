"""``arreg collect --port igtl://… --truth igtl://…`` against the PlusServer stand-in, then the loop and a LUT.

The stand-in streams the simulated lab over loopback OpenIGTLink: EM at 80 Hz and optical at 50 Hz,
both with 20 % period jitter, the optical clock 30 ms late. The freehand collection must find the
offset (within 2 ms), take stations where both streams hold still, and the loop calibration on
the journal must recover ``marker2receiver`` within 1 mm / 0.3 deg; a table built from half the
stations must remove most of the position error on the other half (see the figures below).

The lab is the UNC lab with a receiver whose three coils share one 3 % gain error and are
otherwise perfect: the gain error is a position distortion for the table to remove, while the
UNC receiver's 1.77 deg coil-triad rotation (``assets/labs/unc-lab.toml``) is a fixed rotation
in the receiver frame that no loop calibration can tell from ``marker2receiver``.
"""
import json
import re
from pathlib import Path

import numpy as np
import pytest

from arreg.app.calibration.loop import pose_error
from arreg.app.cli import main
from arreg.app.collection.journal import Journal
from arreg.calib.importers.auxiliary_json import load_auxiliary
from arreg.calib.readings_csv import read_readings, write_readings
from arreg.calib.transforms import Pose
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.lab import Lab
from arreg.tracking.sim.plus_server import EM_DEVICE, OPTICAL_DEVICE, PlusStandIn, StandInConfig

STATIONS = 180  # a table from half of them removes >= 75 % (90 gave 64-71 %: too sparse for the table)
OFFSET_S = 0.030
BOX = ([-0.1, -0.3, 0.6], [0.3, 0.1, 1.0])  # a 0.4 m cube of stations, dense enough for a table


def _gain_receiver_lab(folder: Path) -> Path:
    text = lab_path("unc-lab").read_text()
    head, tail = text.split("[receiver]", 1)
    tail = re.sub(r"coil_matrix = \[\[.*?\]\]", "coil_matrix = [[1.03, 0, 0], [0, 1.03, 0], [0, 0, 1.03]]", tail,
                  count=1, flags=re.S)
    path = folder / "unc-lab-gain-receiver.toml"
    path.write_text(head.replace('name = "unc-lab"', 'name = "unc-lab-gain-receiver"') + "[receiver]" + tail)
    return path


def _json(capsys, argv, with_err=False):
    capsys.readouterr()
    assert main(argv) == 0
    captured = capsys.readouterr()
    return (json.loads(captured.out), captured.err) if with_err else json.loads(captured.out)


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_freehand_collection_loop_and_table(tmp_path, capsys):
    lab = Lab.from_toml(_gain_receiver_lab(tmp_path))
    config = StandInConfig(seed=4, em_rate_hz=80.0, optical_rate_hz=50.0, jitter=0.2, offset_s=OFFSET_S, dwell_s=0.45,
                           move_s=(0.25, 0.4), volume=BOX)
    journal = tmp_path / "j.sqlite"
    with PlusStandIn(lab, config, port=0) as server:
        summary = _json(capsys, ["collect", "--port", server.url(EM_DEVICE), "--truth", server.url(OPTICAL_DEVICE),
                                 "--samples", str(STATIONS), "--journal", str(journal), "--still", "0.3s",
                                 "--max-skew", "5ms", "--no-progress", "--json"], with_err=True)
    summary, err = summary
    assert summary["committed"] == STATIONS and summary["kept"] >= 0.9 * STATIONS
    assert abs(summary["clock_offset_s"] - OFFSET_S) < 0.002
    assert summary["skew_rejected"] > 0  # 50 Hz truth: EM readings more than 5 ms from it exist, and are counted
    assert err.count("\a") == STATIONS and f"station {STATIONS - 1} taken (kept)" in err
    with Journal.open(journal, writable=False) as j:
        meta, records = j.meta(), j.samples()
    assert abs(meta["clock_offset"]["offset_s"] - OFFSET_S) < 0.002 and meta["clock_offset"]["clock"] == "sender"
    assert meta["skew_rejections"] == summary["skew_rejected"] and meta["truth"]["frames"] == "marker2tracker"
    assert meta["devices"]["truth"]["port"] == server.url(OPTICAL_DEVICE)
    assert all(len(r.tracker) == 11 and len(r.truth_raw) == 3 for r in records)

    report = _json(capsys, ["loop", "calibrate", str(journal), "-o", str(tmp_path / "aux.json"), "--json"])
    aux = load_auxiliary(tmp_path / "aux.json")
    marker2receiver = pose_error(Pose.from_matrix(np.linalg.inv(aux.receiver2tip.as_matrix()), "marker", "receiver"),
                                 config.marker2receiver)
    assert marker2receiver["position_mm"] < 1.0 and marker2receiver["angle_deg"] < 0.3, marker2receiver
    assert report["optical"]["marker2receiver"]["position_m"] == pytest.approx(
        aux.receiver2tip.inverse().position_m.tolist())
    tracker2transmitter = pose_error(aux.base2transmitter, Pose(config.tracker2transmitter.position_m,
                                                                config.tracker2transmitter.quat_wxyz, "base",
                                                                "transmitter"))

    assert main(["collect", "export", str(journal), "-o", str(tmp_path / "all.csv"), "--aux",
                 str(tmp_path / "aux.json")]) == 0
    readings = read_readings(tmp_path / "all.csv")
    write_readings(tmp_path / "train.csv", readings.subset(readings.sample % 2 == 0))
    write_readings(tmp_path / "test.csv", readings.subset(readings.sample % 2 == 1))
    # Issue 13's target: a table built from this collection removes >= 75 % of the position error on
    # held-out stations, as the Faro path does (measured: 83 % with 180 stations, 73-81 % with 150, 64-71 % with 90).
    assert main(["lut", "build", str(tmp_path / "train.csv"), "-o", str(tmp_path / "t.npz"), "--resolution", "0.05",
                 "--sigma", "0.04", "--cutoff", "0.12"]) == 0
    result = _json(capsys, ["lut", "evaluate", str(tmp_path / "t.npz"), str(tmp_path / "test.csv"), "--json"])
    before, after = result["position_mm"]["before"]["mean"], result["position_mm"]["after"]["mean"]
    assert result["inside"] >= 0.75 * STATIONS / 2 and after <= 0.25 * before, result["position_mm"]
    assert main(["lut", "build", str(tmp_path / "train.csv"), "-o", str(tmp_path / "p.npz"), "--method",
                 "polynomial"]) == 0
    poly = _json(capsys, ["lut", "evaluate", str(tmp_path / "p.npz"), str(tmp_path / "test.csv"), "--json"])
    assert poly["position_mm"]["after"]["mean"] <= 0.25 * poly["position_mm"]["before"]["mean"], poly["position_mm"]
    print(f"freehand: {STATIONS} stations, offset {1000 * summary['clock_offset_s']:.2f} ms, "
          f"{summary['skew_rejected']} skew rejections; marker2receiver {marker2receiver['position_mm']:.2f} mm "
          f"{marker2receiver['angle_deg']:.3f} deg, tracker2transmitter {tracker2transmitter['position_mm']:.1f} mm; "
          f"held-out position error {before:.2f} -> {after:.2f} mm ({100 * (1 - after / before):.0f} % removed)")
