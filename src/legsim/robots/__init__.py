"""Robots: the MuJoCo model built from a configuration (:mod:`legsim.robots.model`) and leg kinematics."""
