"""The device's ideal-dipole solver lives in :mod:`arreg.calib.physics.ideal_solver` (pure math
the correction's measurement model shares); this name keeps the simulator's old imports working."""
from arreg.calib.physics.ideal_solver import HEMISPHERES, closed_form, project_rotation, refine, solve_pose

__all__ = ["HEMISPHERES", "closed_form", "project_rotation", "refine", "solve_pose"]
