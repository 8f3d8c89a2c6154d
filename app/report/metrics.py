"""``metrics.json``: the report's numbers under stable keys (schema ``arreg.metrics/1``).

Top-level keys (each present only when its input exists; ``missing`` lists the others):

``schema``
    ``"arreg.metrics/1"``; a key is never renamed or removed within a schema version.
``calibration``
    The paper's LUT (``method``) on the pooled independent test sets (``test_sets``), the
    quiet samples inside the table: ``position_mm`` and ``orientation_deg``, each
    ``{before, after}`` -> ``{mean, median, p95, max}``; ``worse.{position,orientation,both}``
    (samples made worse); ``reduction_percent.{position,orientation}`` (of the mean);
    ``inside``/``outside``/``evaluated`` counts; ``paper`` (the paper's Figure 8 numbers).
``dependent``
    The same for the table's own quiet samples (paper §4.3, Figure 7).
``outdoors``
    Uncorrected outdoor error within ``range_m`` of the transmitter (paper §4.5):
    ``position_mm.before``, ``orientation_deg.before``, ``samples``,
    ``corrected_lab_better_than_outdoors`` (the paper's headline comparison).
``methods``
    ``<method>`` -> the ``calibration`` layout, every model on the same held-out samples.
``orientation``
    The paper's §4.7 experiment at several positions (``orientation/study.json``, the demo's
    ``orientation`` step on the run's simulated lab): ``lab``, ``receiver_serial``, ``seed``,
    ``settings`` (positions per axis, grid steps, rolls) and ``positions``, a list with one entry per
    position: ``position_m`` (transmitter frame), ``orientations`` (sweep size),
    ``orientation_deg_mean``/``position_mm_mean`` (mean error over the sweep),
    ``orientation_deg_rms_left_by_position_model`` and ``position_mm_rms_left_by_position_model``
    (RMS of the error vector about its mean over orientations: what any position-indexed
    correction must leave there), ``explained_fraction_orientation`` and
    ``explained_fraction_position`` (cross-validated share of that variance a model linear in
    orientation features explains, 0..1; null when undefined). ``splits`` (when the demo wrote
    ``orientation/splits.json``): ``{random|orientation: {method: {evaluated, position_mm,
    position_vs_reference, orientation_deg, orientation_vs_reference}}}``, ``*_vs_reference`` the
    ratio to lut's error on the same test samples (issue 17).
``table_resolution``
    ``position_mm_mean``, ``position_mm_max``, ``orientation_deg_mean``, ``orientation_deg_max``, ``points``
    (paper §4.2).
``collection``
    ``samples``, ``kept``, ``rejected`` (paper's noise cut-offs).
``loop``, ``intrinsics``, ``head_camera``
    The step's own JSON result, as written to ``loop/loop.json``, ``camera/intrinsics.json``,
    ``camera/head_camera.json``.
``registration``
    ``<variant>`` (``raw``, ``lut``, ``lut+vision``, ``vision``, ``truth``, …) ->
    ``pixels.{mean,median,max}``, ``mm.{…}``, ``pose.{…}``, ``frames.{…}`` as the pipeline reports.
``registration.<variant>.frames_measured``
    frames the variant's statistics come from (frames without a pose or features are excluded).
``pipeline``
    ``fps``, ``realtime_ratio``, ``latency_ms``, ``timing_ms``, and ``faults`` (what the pipeline
    flagged instead of measuring, see :mod:`arreg.app.pipeline.faults`): ``frames_in``,
    ``frames_clean``, ``frames_flagged.{frame_gap, dropout, no_tracker_data, outside_table,
    no_landmarks}``, ``frames_dropped`` (estimated from
    frame-time gaps), ``tracker.{records, duplicate_timestamps, gaps, longest_gap_s}``, ``video``
    (a recording: ``frames``, ``timestamps``, ``frames_without_time``, ``times_without_frame``,
    ``complete``; null otherwise). ``throughput.lut+vision.{fps, realtime_ratio, latency_ms,
    timing_ms}``: ``lut+vision`` alone with rendering and measurement and no recording (the
    demo's throughput step: the live path's speed — the pipeline run's own ``fps`` covers every
    variant plus the recordings); ``throughput.lut+vision.load`` (``throughput/load.json``):
    ``cores``, ``own_processes``, ``load_before``/``load_after`` (1-, 5-, 15-minute load averages),
    ``load_1min`` (the larger 1-minute figure, the one judged), ``busy``, ``attempts`` (each
    measurement's load, ``fps`` and ``realtime_ratio``; two when the first was busy and short).
``trust``
    The demo's ``trust`` step (``trust/``; :mod:`arreg.app.report.trust_section`), each part only
    when its file exists: ``coverage.{method, pooled, sets}`` — the ``lut`` model's 95 % bound on
    the held-out test sets, ``pooled.{position,orientation}.{readings, coverage, sharpness,
    spearman}`` (fractions), ``median_bound_mm``/``median_bound_deg``, ``sets.<name>`` as ``arreg
    lut evaluate``'s ``bound``; ``drift.<lab>.{verdict, expected, samples, used, noisy, outside,
    mean_statistic, mean_threshold, exceedances, exceedance_threshold, max_statistic, max_threshold, mean_residual_m,
    reasons}`` (``arreg lut check`` on a fresh session of ``unc-lab`` and ``unc-lab-cart``);
    ``volume.{method, orientation, spacing_m, shape, calibrated_voxels, calibrated_litres,
    median_bound_m, regions}`` (``arreg lut volume``; ``regions``: one per 1, 2, 5 mm threshold);
    ``distortion_flag``: the flag run's ``registration.json`` ``distortion_flag`` (``truth``:
    sensitivity, specificity, delays) with ``lab``, ``n_frames``, ``size``.
``targets``
    ``<name>`` -> ``{value, target, met, verdict}``: the project's targets checked on this run
    (:mod:`arreg.app.report.targets` says what each measures); ``verdict`` is ``"met"``, ``"not met"``
    or, with ``met`` null, ``"not judged: machine busy (load L on N cores)"`` for a load-sensitive
    target (the real-time ratio) short of its goal on a busy machine; such targets add ``load``.
``provenance``
    ``versions``, ``machine`` (``cpu``, ``cores``, ``platform``, ``load_now`` of the machine writing
    the report), ``config`` (demo.json: settings, seeds, ``started_utc``, ``machine`` the run was
    made on with ``load_at_start``), ``inputs`` (``path``, ``bytes``, ``sha256``).
``missing``
    ``{section: reason}`` for every section whose input is absent.
"""
from __future__ import annotations

from pathlib import Path

from arreg.calib.json_output import write_json

SCHEMA = "arreg.metrics/1"


def write_metrics(path: Path, metrics: dict) -> Path:
    """Write ``{"schema": SCHEMA, **metrics}`` atomically, strict JSON."""
    write_json(path, {"schema": SCHEMA, **metrics})
    return path


def get(metrics: dict, dotted: str):
    """``get(m, "registration.lut+vision.pixels.median")``; None when any key is absent."""
    node = metrics
    for key in dotted.split("."):
        if not isinstance(node, dict) or key not in node:
            return None
        node = node[key]
    return node
