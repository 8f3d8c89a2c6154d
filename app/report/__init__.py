"""Registration error reports: ``build_report(RUN_DIR)`` -> report.html + metrics.json (see :mod:`arreg.app.report.metrics`)."""
