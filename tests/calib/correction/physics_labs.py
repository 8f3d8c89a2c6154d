"""Test helpers for method ``physics``: simulated labs its measurement model does not share
exactly, and a simple orientation split (train near one orientation, test far from it).

The real split evaluation is ``arreg orientation compare --split`` (app/studies); this one is
only what the tests and ``benchmarks/bench_physics.py`` need.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from arreg.calib import rotations as rot
from arreg.calib.samples import SampleSet
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.distorters import FloorImage, InducedSphere
from arreg.tracking.sim.lab import Lab
from arreg.tracking.sim.receiver import Receiver

# another receiver: 1 % gain mismatch, 0.6 % symmetric non-orthogonality, the triad 3.2 deg off
OTHER_COIL_MATRIX = np.array([[0.9712, 0.0431, -0.0352],
                              [-0.0127, 0.9874, 0.0583],
                              [0.0468, -0.0391, 0.9801]])
# an instrument cart parked beside the volume (assets/labs/unc-lab-cart.toml's, a little closer)
EXTRA_OBJECT = InducedSphere((1.5, -0.3, 1.5), 2.7e-2)
OTHER_FLOOR = FloorImage(depth_m=1.8, coefficient=0.8)

PERTURBATIONS = ("receiver", "object", "floor", "all")


def perturbed_lab(kind: str, base: str = "unc-lab") -> Lab:
    """``base`` with another receiver, an extra metal object, another floor, or all three."""
    lab = Lab.from_toml(lab_path(base))
    if kind not in PERTURBATIONS:
        raise ValueError(kind)
    if kind in ("receiver", "all"):
        lab = lab.with_receiver(Receiver("TEST-RX", OTHER_COIL_MATRIX, lab.receiver.field_noise))
    distorters = list(lab.distorters)
    if kind in ("floor", "all"):
        distorters = [OTHER_FLOOR if isinstance(d, FloorImage) else d for d in distorters]
    if kind in ("object", "all"):
        distorters.append(EXTRA_OBJECT)
    return replace(lab, distorters=tuple(distorters))


def orientation_split(samples: SampleSet, within_deg: float, gap_deg: float = 40.0,
                      reference_wxyz=(1.0, 0.0, 0.0, 0.0)) -> tuple[SampleSet, SampleSet]:
    """(train, test): samples whose TRUE orientation is within ``within_deg`` of the reference,
    and those at least ``within_deg + gap_deg`` from it (so every test orientation is at least
    ``gap_deg`` from every training one)."""
    angle = rot.angle_between_deg(samples.truth_quat_wxyz, np.asarray(reference_wxyz, float)[None])
    return samples.subset(angle <= within_deg), samples.subset(angle >= within_deg + gap_deg)
