"""The repository's folders under one import namespace, ``arreg``.

The design keeps ``app/``, ``calib/``, ``tracking/``, ``assets/`` and ``shaders/`` at the top
of the repository; an installed arreg owns only ``arreg...`` import names: ``app/`` is
``arreg.app``, ``calib/`` is ``arreg.calib``, ``tracking/`` is ``arreg.tracking``, and the
data folders ride along as ``arreg/assets`` and ``arreg/shaders``, so a path computed
relative to a module (``tracking/resources.py``) finds them in a checkout and in a wheel alike.
``arreg`` itself is a namespace package: there is no ``arreg/`` folder. Everything else
about the project is in ``pyproject.toml``.
"""
from pathlib import Path

from setuptools import find_packages, setup

CODE = ("app", "calib", "tracking")
DATA = {"assets": ["**/*.toml", "**/*.json", "**/*.csv"], "shaders": ["*.vert", "*.frag"]}

packages, package_dir = [], {}
for top in CODE:
    packages += [f"arreg.{top}"] + [f"arreg.{top}.{sub}" for sub in find_packages(top)]
    package_dir[f"arreg.{top}"] = top
for top in DATA:
    folders = [top] + [str(d) for d in sorted(Path(top).rglob("*")) if d.is_dir()]
    packages += ["arreg." + f.replace("/", ".") for f in folders]
    package_dir[f"arreg.{top}"] = top

setup(packages=packages, package_dir=package_dir,
      package_data={f"arreg.{top}": patterns for top, patterns in DATA.items()})
