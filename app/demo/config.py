"""What the demo does and how big: :class:`DemoConfig`, its seeds, the methods it builds."""
from __future__ import annotations

from dataclasses import dataclass

from arreg.app.report.layout import OUTDOORS, TEST_SETS

FULL_METHODS = ("lut", "polynomial", "rbf-thin-plate", "orientation-lut", "orientation-poly", "physics")
QUICK_METHODS = ("lut", "polynomial")
# Position-only methods: the orientation split compares lut with every other method the run builds
# (physics included: the fitted measurement model of calib/correction/physics.py).
POSITION_ONLY_METHODS = ("lut", "polynomial", "rbf-thin-plate")
# The best orientation-aware method on held-out data (arreg orientation compare) and on the HMD's
# orientations, which a person holding the Faro arm rarely takes: the head-camera stations' tracker
# error after each method is in benchmarks/RESULTS.md.
ORIENTATION_METHOD = "orientation-poly"
# The throughput step's frames: enough for a steady rate, few enough to stay a side measurement.
THROUGHPUT_FRAMES = 90


@dataclass
class DemoConfig:
    """What the demo does. ``quick`` shrinks everything for tests and a first look."""

    out: str = "runs/demo"
    lab: str = "unc-lab"
    outdoor_lab: str = "outdoors"
    samples: int = 12801
    test_samples: int = 300  # per independent set; three sets
    outdoor_samples: int = 350  # enough that about the paper's 87 fall within 1 m of the transmitter
    frames: int = 300
    size: tuple[int, int] = (640, 480)
    seed: int = 1
    methods: tuple[str, ...] = FULL_METHODS
    camera_views: int = 20
    stations: int = 20
    workers: int = 2
    # the board the camera calibrations and the pipeline see: a fixture TOML (None: the packaged
    # assets/fixtures/board.toml); the simulated rig renders it
    fixture: str | None = None
    # the §4.7 sweep: positions at the [volume] box's centre and quartiles (per_axis³ + 1), a coarse
    # azimuth x elevation grid at rolls -40, 0, 40 deg (still samples, so it is quick)
    orientation_per_axis: int = 2
    orientation_az_step_deg: float = 30.0
    orientation_el_step_deg: float = 20.0
    # the orientation split beside the random one (arreg orientation compare): training and test
    # sessions per split; the full size is the paper's budget, about 20 s on two shared cores
    split_train_samples: int = 12801
    split_test_samples: int = 1000
    # the trust step: a fresh session per lab for the drift check (the 20 readings) and the
    # distortion flag's run in the lab where the cart is wheeled in (>= 600 frames: the issue's)
    drift_samples: int = 20
    distortion_frames: int = 600
    quick: bool = False

    @classmethod
    def quick_config(cls, **changes) -> "DemoConfig":
        base = {"samples": 1500, "test_samples": 80, "outdoor_samples": 60, "frames": 12,
                "methods": QUICK_METHODS, "camera_views": 8, "stations": 6,
                "orientation_az_step_deg": 45.0, "orientation_el_step_deg": 30.0, "distortion_frames": 30,
                "split_train_samples": 600, "split_test_samples": 200,
                "quick": True}
        return cls(**{**base, **changes})

    def seeds(self) -> dict[str, int]:
        s = self.seed
        return {"collect": s, **{name: s + 1000 + k for k, name in enumerate(TEST_SETS)}, OUTDOORS: s + 2000,
                "pipeline": s + 3000, "camera": s + 4000,
                "orientation": s + 5000, "drift": s + 6000, "distortion": s + 7000}
