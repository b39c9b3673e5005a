"""Gaits: joint references over time (the contract in :mod:`legsim.gaits.base`).

* :mod:`legsim.gaits.builtin`: hold the posture, a parametric trot;
* :mod:`legsim.gaits.tables`: the paper's per-joint tables (CSV, npz, mat);
* :mod:`legsim.gaits.cpg`: coupled Hopf oscillators, online with contact feedback;
* :mod:`legsim.gaits.registry`: ``gait.type`` -> the gait.
"""
