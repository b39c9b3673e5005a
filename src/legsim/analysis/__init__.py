"""Analysis of runs: metrics, controller tuning, inverse dynamics."""
