"""The dipole field lives in :mod:`arreg.calib.physics.dipole` (pure math the correction's
measurement model shares); this name keeps the simulator's old imports working."""
from arreg.calib.physics.dipole import _CHUNK, dipole_tensor, dipole_tensor_derivative, field_of_sources

__all__ = ["dipole_tensor", "dipole_tensor_derivative", "field_of_sources", "_CHUNK"]
