"""Start ``arreg`` processes without paying the interpreter's start-up each time.

A cold ``python -m arreg.app.cli collect ...`` imports numpy, scipy and the simulated lab before
it takes a sample; a kill campaign of 20-100 runs would be mostly that. :class:`ForkRunner`
imports arreg once in a server process and forks one child
per run: each child is a separate process running ``arreg.app.cli.main(argv)`` — the same code
from the argument parser on, with its own pid, file descriptors and SQLite connections
(none is open before the fork) — so SIGKILL hits it exactly as it would hit ``arreg``.
"""
import json
import os
import subprocess
import sys
from pathlib import Path

_SERVER = r"""
import json, os, sys, traceback
from arreg.app.cli import build_parser, main
build_parser()  # imports every command module once, before any fork
import arreg.app.collection.run, arreg.tracking.sim.lab  # and the collection path's devices
print("ready", flush=True)
for line in sys.stdin:
    argv, log = json.loads(line)
    sys.stdout.flush()
    pid = os.fork()
    if pid == 0:
        try:
            os.dup2(os.open(log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644), 2)
            os.dup2(os.open(os.devnull, os.O_WRONLY), 1)
            code = main(argv)
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 1
        except BaseException:
            traceback.print_exc()
            code = 1
        sys.stderr.flush()
        os._exit(code)
    print(pid, flush=True)
    _, status = os.waitpid(pid, 0)
    print(-os.WTERMSIG(status) if os.WIFSIGNALED(status) else os.WEXITSTATUS(status), flush=True)
"""


class ForkChild:
    """A forked ``arreg`` run, with the ``pid``/``poll``/``wait``/``send_signal`` of a Popen."""

    def __init__(self, runner: "ForkRunner", pid: int):
        self._runner, self.pid, self.returncode = runner, pid, None

    def poll(self) -> int | None:
        if self.returncode is None:
            try:
                os.kill(self.pid, 0)  # still there (or a zombie the server is about to reap)
                return None
            except ProcessLookupError:
                self.returncode = self._runner.wait()
        return self.returncode

    def send_signal(self, sig: int) -> None:
        try:
            os.kill(self.pid, sig)
        except ProcessLookupError:  # ended by itself meanwhile: wait() says how
            pass

    def wait(self) -> int:
        if self.returncode is None:
            self.returncode = self._runner.wait()
        return self.returncode


class ForkRunner:
    """``with ForkRunner(cwd) as runner: child = runner.start(argv, log); ...; child.wait()``."""

    def __init__(self, cwd: Path):
        self._proc = subprocess.Popen([sys.executable, "-c", _SERVER], cwd=cwd, stdin=subprocess.PIPE,
                                      stdout=subprocess.PIPE, text=True)
        ready = self._proc.stdout.readline().strip()
        if ready != "ready":
            raise RuntimeError(f"fork server did not start: {ready!r}")

    def start(self, argv: list[str], log: Path) -> ForkChild:
        """Fork a child running ``arreg argv`` with stderr to ``log`` (one child at a time)."""
        Path(log).write_bytes(b"")  # exists from now on, as for a Popen's stderr file
        self._proc.stdin.write(json.dumps([argv, str(log)]) + "\n")
        self._proc.stdin.flush()
        return ForkChild(self, int(self._proc.stdout.readline()))

    def wait(self) -> int:
        """The current child's return code once it has ended (negative: killed by that signal)."""
        return int(self._proc.stdout.readline())

    def close(self) -> None:
        self._proc.stdin.close()
        self._proc.wait(timeout=30)

    def __enter__(self) -> "ForkRunner":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
