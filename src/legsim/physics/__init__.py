"""Physics: the soil law and its compiled form, the contact that applies it exactly, joint
control, the step's resolution of the soil, and the simulation loop."""
