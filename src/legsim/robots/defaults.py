"""legsim's own default class for what it adds to a robot's spec.

A robot file's defaults (``<default>``, a body's ``childclass``) apply to every element added
to its bodies unless the element names a class: a knee sphere added under dm_control's
quadruped would take its ``knee`` class's ``fromto``, an actuator its ``<general
dyntype="filter">``. Everything legsim adds (the feet's sites, the knee spheres, the ground,
the scene, the soil frames, the PD and soil actuators, the camera) names the class
:data:`OWN`, whose values are MuJoCo's built-in defaults, never the file's.
"""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = ["OWN", "own_default"]

#: the name of legsim's default class in a spec
OWN = "legsim"
#: element kinds legsim adds, whose defaults it resets
_KINDS = ("geom", "site", "joint", "actuator", "camera", "light")
#: attributes not copied: names, references to other elements, the compiler
_SKIP = {"classname", "name", "info", "plugin", "frame", "parent", "id", "signature", "alt", "compiler"}


def own_default(spec: mujoco.MjSpec) -> mujoco.MjsDefault:
    """The spec's ``legsim`` default class, made on first use with MuJoCo's built-in values."""
    found = spec.find_default(OWN)
    if found is not None:
        return found
    fresh = mujoco.MjSpec()  # (kept alive while its defaults are read)
    pristine = fresh.default
    own = spec.add_default(OWN, spec.default)
    for kind in _KINDS:
        src, dst = getattr(pristine, kind), getattr(own, kind)
        for attr in dir(src):
            if attr.startswith("_") or attr in _SKIP:
                continue
            value = getattr(src, attr)
            if callable(value):
                continue
            setattr(dst, attr, value.copy() if isinstance(value, np.ndarray) else value)
    return own
