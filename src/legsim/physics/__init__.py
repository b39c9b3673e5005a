"""Physics: the soil law and its compiled form, the contact that applies it exactly, joint
control, the step's resolution of the soil, and the simulation loop."""

from legsim import kernel_cache  # noqa: E402

kernel_cache.refresh()  # before any kernel compiles: a changed kernel module invalidates its callers' caches
