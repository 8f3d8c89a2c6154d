"""Studies on the simulated labs: the paper's experiments, the orientation-dependence studies, the
restricted-orientation trade-off, and their plots. Each study a command runs returns a result
dataclass with its JSON form; the commands in :mod:`arreg.app.commands` print them."""
