"""Where the repository's data folders are (assets/, shaders/)."""
from __future__ import annotations

from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
ASSETS_DIR = REPO_ROOT / "assets"
SHADERS_DIR = REPO_ROOT / "shaders"
LABS_DIR = ASSETS_DIR / "labs"


def lab_path(name_or_path: str) -> Path:
    """A lab TOML by path, or by bare name under ``assets/labs`` (``unc-lab``)."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        return p
    return LABS_DIR / f"{name_or_path}.toml"
