"""The wheel: only ``arreg...`` names, the data folders inside, and a working ``arreg`` from a clean venv.

The wheel is built from a copy of the checkout's sources (so a stale ``build/`` cannot slip old
files in), installed with ``--no-deps`` into a fresh ``python -m venv``, and run from a temporary
working directory with the dependencies made visible through ``PYTHONPATH=<this venv's
site-packages>``. The project's own editable arreg is installed by a ``.pth`` file, which
``PYTHONPATH`` does not process, so only the wheel's arreg can answer.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
LEFT_OUT = shutil.ignore_patterns(".venv", ".git", "build", "*.egg-info", "runs", "__pycache__", "*.pyc",
                                  ".pytest_cache", ".hypothesis", "out")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    work = tmp_path_factory.mktemp("wheel")
    source = work / "source"
    shutil.copytree(ROOT, source, ignore=LEFT_OUT)
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--quiet", ".",
                    "-w", str(work / "dist")], cwd=source, check=True, capture_output=True)
    (built,) = (work / "dist").glob("arreg-*.whl")
    return built


@pytest.fixture(scope="module")
def venv(wheel, tmp_path_factory) -> Path:
    env_dir = tmp_path_factory.mktemp("venv") / "env"
    subprocess.run([sys.executable, "-m", "venv", str(env_dir)], check=True, capture_output=True)
    subprocess.run([str(env_dir / "bin" / "python"), "-m", "pip", "install", "--quiet", "--no-deps", "--no-index",
                    str(wheel)], check=True, capture_output=True)
    return env_dir


def _run(venv: Path, argv: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["PYTHONPATH"] = sysconfig.get_paths()["purelib"]  # the dependencies, not the editable arreg
    return subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


def test_wheel_holds_only_the_arreg_namespace_and_its_data(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names}
    dist_info = {t for t in tops if t.endswith(".dist-info")}
    assert tops - dist_info == {"arreg"} and len(dist_info) == 1
    assert not any(n.startswith(("app/", "calib/", "tracking/")) for n in names)
    assert {"arreg/app/cli.py", "arreg/calib/rotations.py", "arreg/tracking/resources.py",
            "arreg/assets/labs/unc-lab.toml"} <= set(names)
    assert any(n.startswith("arreg/shaders/") and n.endswith(".vert") for n in names)
    assert any(n.startswith("arreg/shaders/") and n.endswith(".frag") for n in names)
    assert "arreg/__init__.py" not in names  # a namespace package: no arreg/ folder in the checkout


def test_installed_wheel_runs_arreg_with_its_own_data(venv, tmp_path):
    arreg = str(venv / "bin" / "arreg")
    help_run = _run(venv, [arreg, "--help"], tmp_path)
    assert help_run.returncode == 0, help_run.stderr
    assert "usage: arreg" in help_run.stdout and "survey its errors" in help_run.stdout
    survey = _run(venv, [arreg, "sim", "survey", "--poses", "20", "--session", "0", "--json"], tmp_path)
    assert survey.returncode == 0, survey.stderr
    result = json.loads(survey.stdout)
    assert result["lab"] == "unc-lab" and result["ours"]["n"] == 20 and "session" not in result
    where = _run(venv, [str(venv / "bin" / "python"), "-c",
                        "import arreg.app.cli, arreg.tracking.resources as r; print(r.DATA_ROOT); "
                        "print(arreg.app.cli.__file__)"], tmp_path)
    assert where.returncode == 0, where.stderr
    data_root, cli_file = (Path(line).resolve() for line in where.stdout.split())
    assert data_root.is_relative_to(venv.resolve()) and cli_file.is_relative_to(venv.resolve())
    assert (data_root / "assets" / "labs" / "unc-lab.toml").is_file()
    assert list(tmp_path.iterdir()) == []  # nothing written where it ran
