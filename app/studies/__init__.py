"""Studies on the simulated labs: the paper's experiments and the orientation-dependence studies."""
