"""One timed ``lut+vision`` run for ``bench_pipeline``'s before/after comparison.

    python benchmarks/frame_path_child.py current|baseline MODEL.npz OUT_DIR N_FRAMES

``current`` runs the installed ``arreg``; ``baseline`` the checkout on ``PYTHONPATH`` from
before the ``arreg`` namespace (top-level ``app``). Prints the run's figures as one JSON line;
``OUT_DIR/registration_frames.csv`` is what the comparison checks for identity.
"""
import json
import sys

which, model, out, n_frames = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
if which == "current":
    from arreg.app.pipeline.config import PipelineConfig
    from arreg.app.pipeline.run import run_pipeline
else:
    from app.pipeline.config import PipelineConfig
    from app.pipeline.run import run_pipeline

config = PipelineConfig.simulated("unc-lab", models={"lut": model}, n_frames=n_frames, variants=["lut+vision"],
                                  record=False, overlap=False)
r = run_pipeline(config, out, show_progress=False)
print(json.dumps({"fps": r["fps"], "realtime_ratio": r["realtime_ratio"], "timing_ms": r["timing_ms"]}))
