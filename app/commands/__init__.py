"""One module per top-level sub-command; each defines ``register(subparsers)``.

``arreg.app.cli`` imports every module here, so adding a command is adding a file.
"""
