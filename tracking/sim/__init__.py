"""The simulated lab: a physics model of the paper's room standing in for the hardware.

A chain of small models, one per file, composed by :class:`arreg.tracking.sim.lab.Lab`:

* ``dipole``     — field of point magnetic dipoles (the transmitter and every distorter; the
  math is :mod:`arreg.calib.physics.dipole`, shared with the correction's measurement model);
* ``distorters`` — the metal floor (image dipole), conduit (induced line), CRTs (induced spheres);
* ``receiver``   — the receiver's imperfect coils and its noise;
* ``solver``     — the device's ideal-dipole pose solver (closed form + Gauss-Newton; the math is
  :mod:`arreg.calib.physics.ideal_solver`);
* ``faro``       — the simulated Faro arm (truth tracker) and the lab's transformation loop;
* ``operator``   — a human collecting samples with the arm;
* ``survey``     — error statistics of a lab against the paper's numbers;
* ``config``     — TOML loading and validation.
"""
