"""The whole story on the simulated UNC lab, one function per step (``arreg demo``, ``make demo``).

Steps, in order (:mod:`arreg.app.demo.steps`; each prints its progress on stderr and its time
in the summary):

1. ``collect``    12801 samples through the FOB protocol (in-process emulator) with the
                  simulated Faro arm into a crash-safe journal, exported as the interchange CSV;
                  re-running the demo on the same folder resumes the journal. Meanwhile, in a
                  second process: the three independent test sets and the outdoor set (paper
                  §4.4, §4.5, independent seeds) and the camera intrinsics from rendered views.
2. ``loop``       transformation-loop calibration from the journal, errors vs simulator truth.
3. ``correction`` the paper's LUT, the baselines (polynomial, RBF) and the orientation-aware
                  table from the same samples (two at a time in a process pool).
4. ``orientation`` the paper's §4.7 experiment (one position, many orientations) at the volume's
                  centre and a 2x2x2 grid, on the run's simulated lab: orientation and position
                  error against azimuth, elevation and roll, and how much of it orientation explains;
                  then lut and the orientation-aware methods on a random and an orientation split
                  (trained within 70° of level, tested ≥ 40° from every training orientation).
5. ``head-camera`` head-to-camera calibration of the simulated HMD rig from stations whose
                  tracker poses are corrected by the orientation-aware table (the paper's point:
                  a better tracker gives a better auxiliary calibration).
6. ``pipeline``   the see-through pipeline on that same rig, over a head trajectory looking at
                  the fixture, using the calibrated intrinsics and cam2receiver (not the
                  simulator's truth); every variant on the same frames.
7. ``throughput`` the throughput figure the report judges: ``lut+vision`` alone with rendering
                  and measurement, no recording, on the same rig and calibration (the
                  ``pipeline`` step's fps is that of every variant plus the recordings).
8. ``trust``      how far the ``lut`` model can be trusted (:mod:`arreg.app.demo.trust`): its 95 %
                  bound against the actual residual on the held-out sets, the drift check on a
                  fresh session from ``unc-lab`` (valid) and ``unc-lab-cart`` (recalibrate), the
                  safe-volume map, and the distortion flag's run in ``unc-lab-cart-arrives``
                  (320x240, ``lut`` only, 600 frames), which runs in the second process from the
                  end of ``correction`` on.
9. ``report``     ``report.html`` and ``metrics.json`` (:func:`arreg.app.report.build.build_report`).

:func:`run_demo` runs them (:mod:`arreg.app.demo.run`), :class:`DemoConfig` says how big
(:mod:`arreg.app.demo.config`), :func:`arreg.app.demo.summary.print_summary` prints the table.

Run directory layout (``runs/demo`` by default; :class:`arreg.app.report.layout.RunLayout`)::

    RUN_DIR/
      demo.json               settings, seeds, start time and machine, per-step wall times, notes
      report.html             self-contained report (figures embedded)
      metrics.json            stable keys, see arreg.app.report.metrics
      figures/*.png           the report's figures
      collection/journal.sqlite  SQLite (WAL) journal, one transaction per sample
      collection/samples.csv  interchange CSV of every committed sample
      loop/loop.json          loop calibration: transforms, residuals, errors vs truth
      loop/aux.json           the estimated auxiliary transforms (arreg collect --aux)
      correction/<method>.npz one model per method (lut, polynomial, rbf-thin-plate, orientation-lut)
      evaluation/test-1.csv .. test-3.csv, outdoors.csv   held-out interchange CSVs
      orientation/study.json  the §4.7 sweeps at several positions (arreg.app.report.orientation)
      orientation/splits.json the methods on a random and an orientation split (arreg orientation compare)
      camera/intrinsics.json, camera/head_camera.json     (when the camera step ran)
      pipeline/registration_frames.csv, registration.json, comparison.mkv, comparison.mp4, stills/*.png
      throughput/registration.json   lut+vision alone, for the throughput figure
      throughput/load.json    the load average before and after each throughput attempt (busy: retried once)
      trust/coverage.json, drift.json (+ drift-<lab>.csv), volume.nrrd, volume.json, volume_slice.png
      trust/distortion/registration.json, registration_frames.csv, provenance.json   the flag's run

Determinism: every step's seed is derived from ``DemoConfig.seed``; the process pool only
runs steps that share no state, so results do not depend on scheduling.
"""
from arreg.app.demo.config import DemoConfig
from arreg.app.demo.run import DemoResult, run_demo

__all__ = ["DemoConfig", "DemoResult", "run_demo"]
