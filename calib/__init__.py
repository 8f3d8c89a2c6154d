"""Pure algorithms, no devices: pose math, averaging, correction models, loop solvers, metrics."""
