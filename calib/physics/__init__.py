"""The electromagnetic tracker's measurement physics, as pure math (no simulator state).

* :mod:`dipole` — the field of point magnetic dipoles (the dipole tensor ``T(d)``);
* :mod:`ideal_solver` — the device's own pose solver, which assumes an ideal dipole field;
* :mod:`measurement_model` — a parametric model of what a real device measures (receiver
  coil matrix, transmitter coil matrix, floor image), fitted to paired samples;
* :mod:`pose_inversion` — undoing that model for one reading (the ``physics`` method).

The simulator (:mod:`arreg.tracking.sim`) builds its lab from the first two; the correction
method :mod:`arreg.calib.correction.physics` fits the last two to calibration samples.
"""
