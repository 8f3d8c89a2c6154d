"""Tests of the command modules, one file per command (``app/commands/X.py`` -> ``test_X.py``).

A package, so their names may repeat those of the library tests (``tests/calib/correction/test_lut.py``).
"""
