"""One module per sub-command, each defining ``configure(parser)``; :mod:`arreg.app.cli` lists them.

A command module parses, calls one library function and prints: the work lives in the
library (``arreg.app.calibration``, ``arreg.app.pipeline``, ...), where a second caller (the
demo, a test, a notebook) calls it directly. At import time a command module imports only
the standard library and light arreg modules, so ``arreg CMD --help`` starts at once.
"""
