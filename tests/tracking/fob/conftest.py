import numpy as np
import pytest

from arreg.tracking.fob.driver import FobConfig
from arreg.tracking.fob.emulator import FobEmulator
from arreg.tracking.fob.pose_sources import IdealLab, PushedPoseSource, TrajectorySource
from arreg.tracking.fob.trajectory import head_motion
from arreg.tracking.fob.transport import InProcessSerial
from arreg.tracking.fob.units import EmulatorConfig

#: Short waits: the emulator configures instantly (the in-process clock skips them anyway).
FAST = dict(rts_pulse_s=0.01, reset_wait_s=0.01, autoconfig_wait_before_s=0.01, autoconfig_wait_after_s=0.05)


def fast_config(**kw) -> FobConfig:
    return FobConfig(**{**FAST, **kw})


def pushed_port(birds=1, ert=False, **emu_kw):
    """In-process port to an ideal-lab emulator whose true poses the test pushes."""
    source = PushedPoseSource(IdealLab(), np.random.default_rng(0))
    emu = FobEmulator(source, EmulatorConfig(birds=birds, ert=ert, **emu_kw))
    return InProcessSerial(emu, timeout=0.1)


def head_emulator(birds=1, ert=False, faults=None, **emu_kw):
    source = TrajectorySource(head_motion(), IdealLab(), np.random.default_rng(0))
    return FobEmulator(source, EmulatorConfig(birds=birds, ert=ert, **emu_kw), faults)


@pytest.fixture
def fast():
    return fast_config
