"""Where arreg's data folders are (assets/, shaders/), in a checkout and in a wheel alike."""
from __future__ import annotations

from pathlib import Path

# The folder holding assets/ and shaders/ beside the code folders: the checkout's top in a
# checkout (setup.py maps arreg.tracking to tracking/ there), site-packages/arreg in a wheel
# (the wheel installs tracking/ as arreg/tracking/ and the data as arreg/assets/, arreg/shaders/).
# Either way it is the parent of this module's folder, so one relative path finds the data.
DATA_ROOT = Path(__file__).resolve().parents[1]
ASSETS_DIR = DATA_ROOT / "assets"
SHADERS_DIR = DATA_ROOT / "shaders"
LABS_DIR = ASSETS_DIR / "labs"


def lab_path(name_or_path: str) -> Path:
    """A lab TOML by path, or by bare name under ``assets/labs`` (``unc-lab``)."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        return p
    return LABS_DIR / f"{name_or_path}.toml"
