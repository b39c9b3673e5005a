"""Studies: parameter sweeps, optimisation and the executors that run their points."""
