"""One exception for bad input, so every command reports it the same way.

``str(InputError(...))`` is a single line naming the file, the place (line, field or
byte) and the reason; the CLI prints it and exits with status 2.
"""
from __future__ import annotations

import os


class InputError(ValueError):
    def __init__(self, path: str | os.PathLike | None, where: str | None, reason: str):
        self.path = None if path is None else os.fspath(path)
        self.where = where
        self.reason = reason
        parts = [p for p in (self.path, where) if p]
        super().__init__(": ".join(parts + [reason]))
