"""Correction models as files, what ``arreg lut`` runs: build one from an interchange CSV
(:mod:`.build_file`), correct a CSV with one (:mod:`.apply_file`), and score one on test
samples (:mod:`.evaluate_file`). The models themselves are :mod:`arreg.calib.correction`."""
