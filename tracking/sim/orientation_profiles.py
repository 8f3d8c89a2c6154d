"""The names of the receiver orientation profiles a simulated session can use.

* ``human``: the receiver held roughly level on the rod and turned freely in azimuth, as the
  paper's operator held it (:func:`arreg.tracking.sim.operator.human_orientations`);
* ``hmd``: restricted to the head rig's views of the board, outside-looking-in
  (:mod:`arreg.tracking.sim.hmd_profile`).

Names only, in their own module, so a command offers them as choices without numpy.
"""
ORIENTATION_PROFILES = ("human", "hmd")
