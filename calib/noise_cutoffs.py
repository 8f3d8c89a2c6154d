"""The paper's §3.2 noise cut-offs: a sample whose readings spread more than these is
rejected before fitting.

Tracker (FOB): 20 mm position and 0.05 orientation (the unit-vector metric, about 2.9°);
truth (Faro arm): 7.5 mm and 0.018 (about 1.0°). Plain numbers in their own module, so a
command can offer them as option defaults without importing numpy.
"""
MAX_NOISE_POS_M = 0.020
MAX_NOISE_ORI = 0.05
TRUTH_MAX_NOISE_POS_M = 0.0075
TRUTH_MAX_NOISE_ORI = 0.018
