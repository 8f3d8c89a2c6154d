import re

from arreg.app.report.targets import MEASURES, check_targets
from arreg.app.report.targets_section import targets_section

EVERY_INPUT = {
    "calibration": {"reduction_percent": {"position": 80.0, "orientation": 45.0}},
    "outdoors": {"corrected_lab_better_than_outdoors": True},
    "registration": {"raw": {"pixels": {"median": 30.0}}, "lut": {"pixels": {"median": 10.0}},
                     "lut+vision": {"pixels": {"median": 1.0}}},
    "head_camera": {"truth": {"rotation_error_deg": 0.2, "translation_error_mm": 1.0}},
    "pipeline": {"realtime_ratio": 2.5},
    "trust": {"coverage": {"pooled": {"position": {"coverage": 0.951, "sharpness": 1.6, "spearman": 0.62},
                                      "orientation": {"coverage": 0.948}}},
              "drift": {"unc-lab": {"verdict": "valid"}, "unc-lab-cart": {"verdict": "recalibrate"}},
              "distortion_flag": {"truth": {"sensitivity": 0.97, "specificity": 0.95, "frames_late_max": 1}}},
    "orientation": {"splits": {"orientation": {
        "lut": {"position_vs_reference": 1.0, "orientation_vs_reference": 1.0},
        "orientation-poly": {"position_vs_reference": 0.8, "orientation_vs_reference": 0.26},
        "physics": {"position_vs_reference": 0.11, "orientation_vs_reference": 0.4}}}},
}


def test_every_target_is_named_by_what_it_measures():
    targets = check_targets(EVERY_INPUT)
    assert set(targets) == set(MEASURES)
    assert all(t["met"] for t in targets.values())
    page = targets_section(targets)
    for key, measures in MEASURES.items():
        assert f'title="metrics.json: targets.{key}">{measures}</td>' in page.replace("&#x27;", "'")
    assert not re.search(r"issue", page + str(targets), re.IGNORECASE)


def test_only_targets_with_inputs_are_checked():
    assert check_targets({}) == {}
    assert set(check_targets({"pipeline": {"realtime_ratio": 1.5}})) == {"pipeline_realtime_ratio"}


def test_bound_coverage_must_be_neither_loose_nor_tight_and_drift_verdicts_exact():
    def judged(coverage, cart="recalibrate", lab="valid"):
        t = check_targets({"trust": {"coverage": {"pooled": {"position": {"coverage": coverage}}},
                                     "drift": {"unc-lab": {"verdict": lab}, "unc-lab-cart": {"verdict": cart}}}})
        return (t["bound_coverage_position_percent"]["met"], t["drift_check_flags_cart_lab"]["met"],
                t["drift_check_passes_unchanged_lab"]["met"])
    assert judged(0.95) == (True, True, True)
    assert judged(0.98)[0] is False and judged(0.92)[0] is False  # too loose a bound fails as a too tight one
    assert judged(0.95, cart="valid", lab="recalibrate") == (True, False, False)


def _realtime(ratio, busy, load_1min=3.6):
    alone = {"realtime_ratio": ratio, "load": {"load_1min": load_1min, "cores": 2, "busy": busy}}
    return check_targets({"pipeline": {"throughput": {"lut+vision": alone}}})["pipeline_realtime_ratio"]


def test_realtime_target_on_a_busy_machine_is_not_judged_unless_met():
    short = _realtime(1.2, busy=True)
    assert short["met"] is None and short["verdict"] == "not judged: machine busy (load 3.60 on 2 cores)"
    assert short["load"] == 3.6
    assert _realtime(2.5, busy=True)["met"] is True  # a busy machine only slows: met stays met
    quiet = _realtime(1.2, busy=False, load_1min=0.8)
    assert quiet["met"] is False and quiet["verdict"] == "not met" and quiet["load"] == 0.8
    page = targets_section({"pipeline_realtime_ratio": short})
    assert "not judged: machine busy (load 3.60 on 2 cores)" in page and "1-minute load 3.60" in page


def test_the_orientation_split_is_judged_by_the_best_method_besides_lut():
    targets = check_targets(EVERY_INPUT)
    assert targets["orientation_split_position_ratio"]["value"] == 0.11  # physics
    assert targets["orientation_split_orientation_ratio"]["value"] == 0.26  # orientation-poly
    only_lut = {"orientation": {"splits": {"orientation": {"lut": {"position_vs_reference": 1.0}}}}}
    assert "orientation_split_position_ratio" not in check_targets(only_lut)
    worse = {"orientation": {"splits": {"orientation": {"orientation-poly": {"position_vs_reference": 0.83,
                                                                               "orientation_vs_reference": 0.31}}}}}
    assert not any(t["met"] for t in check_targets(worse).values())
