<!-- A mammal-like quadruped with three-joint legs (hip abduction, hip flexion, knee), written for
     legsim's robot import. The same robot is examples/robots/quadruped3.urdf. SI units, radians;
     x forward, z up. Legs: fl, fr, rl, rr = legsim's legs 1-4. -->
<mujoco model="quadruped3">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002"/>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1"/>
    <body name="trunk" pos="0 0 0.5">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="30" fullinertia="0.28125 0.95625 1.125 0 0 0"/>
      <geom name="trunk_box" type="box" size="0.3 0.15 0.075" rgba="0.3 0.45 0.75 1"/>
      <body name="fl_hip" pos="0.25 0.2 0">
        <joint name="fl_abduction" axis="1 0 0" range="-0.6 0.6" actuatorfrcrange="-100 100"/>
        <inertial pos="0 0 0" mass="0.3" fullinertia="0.000108 0.000108 0.000108 0 0 0"/>
        <geom name="fl_hip_geom" type="sphere" size="0.03" rgba="0.6 0.6 0.65 1"/>
        <body name="fl_thigh">
          <joint name="fl_hip_flexion" axis="0 -1 0" range="-1.6 1.6" actuatorfrcrange="-100 100"/>
          <inertial pos="0 0 -0.1" mass="0.7" fullinertia="0.00240333333 0.00240333333 0.00014 0 0 0"/>
          <geom name="fl_thigh_geom" type="cylinder" fromto="0 0 0 0 0 -0.2" size="0.02" rgba="0.75 0.75 0.78 1"/>
          <body name="fl_shank" pos="0 0 -0.2">
            <joint name="fl_knee" axis="0 -1 0" range="-2.6 0.4" actuatorfrcrange="-100 100"/>
            <inertial pos="0 0 -0.1" mass="0.7" fullinertia="0.00240333333 0.00240333333 0.00014 0 0 0"/>
            <geom name="fl_shank_geom" type="cylinder" fromto="0 0 0 0 0 -0.2" size="0.02" rgba="0.65 0.65 0.7 1"/>
            <geom name="fl_foot_geom" type="sphere" pos="0 0 -0.2" size="0.02" rgba="0.3 0.3 0.3 1"/>
            <site name="fl_foot" pos="0 0 -0.2" size="0.02"/>
          </body>
        </body>
      </body>
      <body name="fr_hip" pos="0.25 -0.2 0">
        <joint name="fr_abduction" axis="1 0 0" range="-0.6 0.6" actuatorfrcrange="-100 100"/>
        <inertial pos="0 0 0" mass="0.3" fullinertia="0.000108 0.000108 0.000108 0 0 0"/>
        <geom name="fr_hip_geom" type="sphere" size="0.03" rgba="0.6 0.6 0.65 1"/>
        <body name="fr_thigh">
          <joint name="fr_hip_flexion" axis="0 -1 0" range="-1.6 1.6" actuatorfrcrange="-100 100"/>
          <inertial pos="0 0 -0.1" mass="0.7" fullinertia="0.00240333333 0.00240333333 0.00014 0 0 0"/>
          <geom name="fr_thigh_geom" type="cylinder" fromto="0 0 0 0 0 -0.2" size="0.02" rgba="0.75 0.75 0.78 1"/>
          <body name="fr_shank" pos="0 0 -0.2">
            <joint name="fr_knee" axis="0 -1 0" range="-2.6 0.4" actuatorfrcrange="-100 100"/>
            <inertial pos="0 0 -0.1" mass="0.7" fullinertia="0.00240333333 0.00240333333 0.00014 0 0 0"/>
            <geom name="fr_shank_geom" type="cylinder" fromto="0 0 0 0 0 -0.2" size="0.02" rgba="0.65 0.65 0.7 1"/>
            <geom name="fr_foot_geom" type="sphere" pos="0 0 -0.2" size="0.02" rgba="0.3 0.3 0.3 1"/>
            <site name="fr_foot" pos="0 0 -0.2" size="0.02"/>
          </body>
        </body>
      </body>
      <body name="rl_hip" pos="-0.25 0.2 0">
        <joint name="rl_abduction" axis="1 0 0" range="-0.6 0.6" actuatorfrcrange="-100 100"/>
        <inertial pos="0 0 0" mass="0.3" fullinertia="0.000108 0.000108 0.000108 0 0 0"/>
        <geom name="rl_hip_geom" type="sphere" size="0.03" rgba="0.6 0.6 0.65 1"/>
        <body name="rl_thigh">
          <joint name="rl_hip_flexion" axis="0 -1 0" range="-1.6 1.6" actuatorfrcrange="-100 100"/>
          <inertial pos="0 0 -0.1" mass="0.7" fullinertia="0.00240333333 0.00240333333 0.00014 0 0 0"/>
          <geom name="rl_thigh_geom" type="cylinder" fromto="0 0 0 0 0 -0.2" size="0.02" rgba="0.75 0.75 0.78 1"/>
          <body name="rl_shank" pos="0 0 -0.2">
            <joint name="rl_knee" axis="0 -1 0" range="-2.6 0.4" actuatorfrcrange="-100 100"/>
            <inertial pos="0 0 -0.1" mass="0.7" fullinertia="0.00240333333 0.00240333333 0.00014 0 0 0"/>
            <geom name="rl_shank_geom" type="cylinder" fromto="0 0 0 0 0 -0.2" size="0.02" rgba="0.65 0.65 0.7 1"/>
            <geom name="rl_foot_geom" type="sphere" pos="0 0 -0.2" size="0.02" rgba="0.3 0.3 0.3 1"/>
            <site name="rl_foot" pos="0 0 -0.2" size="0.02"/>
          </body>
        </body>
      </body>
      <body name="rr_hip" pos="-0.25 -0.2 0">
        <joint name="rr_abduction" axis="1 0 0" range="-0.6 0.6" actuatorfrcrange="-100 100"/>
        <inertial pos="0 0 0" mass="0.3" fullinertia="0.000108 0.000108 0.000108 0 0 0"/>
        <geom name="rr_hip_geom" type="sphere" size="0.03" rgba="0.6 0.6 0.65 1"/>
        <body name="rr_thigh">
          <joint name="rr_hip_flexion" axis="0 -1 0" range="-1.6 1.6" actuatorfrcrange="-100 100"/>
          <inertial pos="0 0 -0.1" mass="0.7" fullinertia="0.00240333333 0.00240333333 0.00014 0 0 0"/>
          <geom name="rr_thigh_geom" type="cylinder" fromto="0 0 0 0 0 -0.2" size="0.02" rgba="0.75 0.75 0.78 1"/>
          <body name="rr_shank" pos="0 0 -0.2">
            <joint name="rr_knee" axis="0 -1 0" range="-2.6 0.4" actuatorfrcrange="-100 100"/>
            <inertial pos="0 0 -0.1" mass="0.7" fullinertia="0.00240333333 0.00240333333 0.00014 0 0 0"/>
            <geom name="rr_shank_geom" type="cylinder" fromto="0 0 0 0 0 -0.2" size="0.02" rgba="0.65 0.65 0.7 1"/>
            <geom name="rr_foot_geom" type="sphere" pos="0 0 -0.2" size="0.02" rgba="0.3 0.3 0.3 1"/>
            <site name="rr_foot" pos="0 0 -0.2" size="0.02"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="fl_abduction_servo" joint="fl_abduction" kp="600" kv="15" forcerange="-100 100"/>
    <position name="fl_hip_flexion_servo" joint="fl_hip_flexion" kp="600" kv="15" forcerange="-100 100"/>
    <position name="fl_knee_servo" joint="fl_knee" kp="600" kv="15" forcerange="-100 100"/>
    <position name="fr_abduction_servo" joint="fr_abduction" kp="600" kv="15" forcerange="-100 100"/>
    <position name="fr_hip_flexion_servo" joint="fr_hip_flexion" kp="600" kv="15" forcerange="-100 100"/>
    <position name="fr_knee_servo" joint="fr_knee" kp="600" kv="15" forcerange="-100 100"/>
    <position name="rl_abduction_servo" joint="rl_abduction" kp="600" kv="15" forcerange="-100 100"/>
    <position name="rl_hip_flexion_servo" joint="rl_hip_flexion" kp="600" kv="15" forcerange="-100 100"/>
    <position name="rl_knee_servo" joint="rl_knee" kp="600" kv="15" forcerange="-100 100"/>
    <position name="rr_abduction_servo" joint="rr_abduction" kp="600" kv="15" forcerange="-100 100"/>
    <position name="rr_hip_flexion_servo" joint="rr_hip_flexion" kp="600" kv="15" forcerange="-100 100"/>
    <position name="rr_knee_servo" joint="rr_knee" kp="600" kv="15" forcerange="-100 100"/>
  </actuator>
</mujoco>
