"""Provenance of a report: software versions, the run's configuration and seeds, input hashes."""
from __future__ import annotations

import platform
import subprocess
from pathlib import Path

from arreg.calib.provenance import file_sha256, package_version
from arreg.tracking.resources import DATA_ROOT

PACKAGES = ("arreg", "numpy", "scipy", "opencv-python-headless", "moderngl", "matplotlib", "pyapriltags")


def versions() -> dict[str, str]:
    """Python, the packages the numbers depend on, and the source tree's git commit."""
    out = {"python": platform.python_version(), "platform": platform.platform()}
    out.update({name: package_version(name) for name in PACKAGES})
    # in a checkout the data root is the checkout's top, where git knows the commit; in a wheel
    # it is site-packages/arreg and git knows none (nothing is recorded)
    try:
        commit = subprocess.run(["git", "-C", str(DATA_ROOT), "rev-parse", "HEAD"], capture_output=True,
                                text=True, timeout=10)
        dirty = subprocess.run(["git", "-C", str(DATA_ROOT), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10)
        if commit.returncode == 0:
            out["git_commit"] = commit.stdout.strip() + (" (modified)" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        pass
    return out


def cpu_model() -> str | None:
    """The CPU's model name from /proc/cpuinfo (Linux); None elsewhere."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return None


def machine() -> dict:
    """What the numbers ran on: ``cpu`` (model), ``cores`` (usable by this process), ``platform``."""
    from arreg.app.demo.load import cores

    return {"cpu": cpu_model(), "cores": cores(), "platform": platform.platform()}


def input_files(paths: list[Path], root: Path) -> list[dict]:
    """Each input as ``{"path" (relative to the run), "bytes", "sha256"}``, in the given order."""
    out = []
    for p in dict.fromkeys(paths):  # keep order, drop repeats
        rel = p.relative_to(root) if p.is_relative_to(root) else p
        out.append({"path": str(rel), "bytes": p.stat().st_size, "sha256": file_sha256(p)})
    return out


def provenance(inputs: list[Path], root: Path, config: dict | None) -> dict:
    """``{"versions", "machine" (the one writing the report, its 1-minute ``load_now``), "config" (the
    run's demo.json settings, seeds included), "inputs"}``."""
    from arreg.app.demo.load import load_average

    now = load_average()
    return {"versions": versions(), "machine": {**machine(), "load_now": now[0] if now else None},
            "config": config or {}, "inputs": input_files(inputs, root)}
