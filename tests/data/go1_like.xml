<!-- A stand-in for MuJoCo Menagerie's unitree_go1/go1.xml, written for legsim's tests: the element names
     and the leg geometry the mapping in docs/robots.md relies on (bodies FL_hip, FL_thigh, FL_calf; joints
     FL_hip_joint, FL_thigh_joint, FL_calf_joint; foot sites FL, ...; an unnamed free joint; position servos;
     a keyframe), with primitive shapes and round masses in place of the meshes. Not the Go1's own values. -->
<mujoco model="go1_like">
  <compiler angle="radian" autolimits="true"/>
  <option cone="elliptic" impratio="100"/>
  <default>
    <default class="go1">
      <joint axis="0 1 0" damping="2" armature="0.01" frictionloss="0.2"/>
      <position kp="100" forcerange="-23.7 23.7"/>
      <default class="abduction">
        <joint axis="1 0 0" damping="1" range="-0.863 0.863"/>
      </default>
      <default class="hip"><joint range="-0.686 4.501"/></default>
      <default class="knee">
        <joint range="-2.818 -0.888"/>
        <position forcerange="-35.55 35.55"/>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="trunk" pos="0 0 0.445" childclass="go1">
      <freejoint/>
      <inertial pos="0.02 0 0" mass="5.2" diaginertia="0.017 0.063 0.072"/>
      <geom type="box" size="0.13 0.05 0.057"/>
      <site name="imu"/>
      <body name="FR_hip" pos="0.188 -0.047 0">
        <inertial pos="0 0 0" mass="0.7" diaginertia="0.0007 0.0005 0.0004"/>
        <joint class="abduction" name="FR_hip_joint"/>
        <geom type="cylinder" size="0.046 0.02" quat="1 1 0 0"/>
        <body name="FR_thigh" pos="0 -0.08 0">
          <inertial pos="0 0 -0.03" mass="1.0" diaginertia="0.0048 0.0046 0.0007"/>
          <joint class="hip" name="FR_thigh_joint"/>
          <geom type="capsule" size="0.015" fromto="0 0 0 0 0 -0.2"/>
          <body name="FR_calf" pos="0 0 -0.213">
            <inertial pos="0 0 -0.15" mass="0.2" diaginertia="0.0015 0.0015 0.00004"/>
            <joint class="knee" name="FR_calf_joint"/>
            <geom type="capsule" size="0.01" fromto="0 0 0 0 0 -0.2"/>
            <geom name="FR" type="sphere" size="0.023" pos="0 0 -0.213"/>
            <site name="FR" pos="0 0 -0.213" size="0.023"/>
          </body>
        </body>
      </body>
      <body name="FL_hip" pos="0.188 0.047 0">
        <inertial pos="0 0 0" mass="0.7" diaginertia="0.0007 0.0005 0.0004"/>
        <joint class="abduction" name="FL_hip_joint"/>
        <geom type="cylinder" size="0.046 0.02" quat="1 1 0 0"/>
        <body name="FL_thigh" pos="0 0.08 0">
          <inertial pos="0 0 -0.03" mass="1.0" diaginertia="0.0048 0.0046 0.0007"/>
          <joint class="hip" name="FL_thigh_joint"/>
          <geom type="capsule" size="0.015" fromto="0 0 0 0 0 -0.2"/>
          <body name="FL_calf" pos="0 0 -0.213">
            <inertial pos="0 0 -0.15" mass="0.2" diaginertia="0.0015 0.0015 0.00004"/>
            <joint class="knee" name="FL_calf_joint"/>
            <geom type="capsule" size="0.01" fromto="0 0 0 0 0 -0.2"/>
            <geom name="FL" type="sphere" size="0.023" pos="0 0 -0.213"/>
            <site name="FL" pos="0 0 -0.213" size="0.023"/>
          </body>
        </body>
      </body>
      <body name="RR_hip" pos="-0.188 -0.047 0">
        <inertial pos="0 0 0" mass="0.7" diaginertia="0.0007 0.0005 0.0004"/>
        <joint class="abduction" name="RR_hip_joint"/>
        <geom type="cylinder" size="0.046 0.02" quat="1 1 0 0"/>
        <body name="RR_thigh" pos="0 -0.08 0">
          <inertial pos="0 0 -0.03" mass="1.0" diaginertia="0.0048 0.0046 0.0007"/>
          <joint class="hip" name="RR_thigh_joint"/>
          <geom type="capsule" size="0.015" fromto="0 0 0 0 0 -0.2"/>
          <body name="RR_calf" pos="0 0 -0.213">
            <inertial pos="0 0 -0.15" mass="0.2" diaginertia="0.0015 0.0015 0.00004"/>
            <joint class="knee" name="RR_calf_joint"/>
            <geom type="capsule" size="0.01" fromto="0 0 0 0 0 -0.2"/>
            <geom name="RR" type="sphere" size="0.023" pos="0 0 -0.213"/>
            <site name="RR" pos="0 0 -0.213" size="0.023"/>
          </body>
        </body>
      </body>
      <body name="RL_hip" pos="-0.188 0.047 0">
        <inertial pos="0 0 0" mass="0.7" diaginertia="0.0007 0.0005 0.0004"/>
        <joint class="abduction" name="RL_hip_joint"/>
        <geom type="cylinder" size="0.046 0.02" quat="1 1 0 0"/>
        <body name="RL_thigh" pos="0 0.08 0">
          <inertial pos="0 0 -0.03" mass="1.0" diaginertia="0.0048 0.0046 0.0007"/>
          <joint class="hip" name="RL_thigh_joint"/>
          <geom type="capsule" size="0.015" fromto="0 0 0 0 0 -0.2"/>
          <body name="RL_calf" pos="0 0 -0.213">
            <inertial pos="0 0 -0.15" mass="0.2" diaginertia="0.0015 0.0015 0.00004"/>
            <joint class="knee" name="RL_calf_joint"/>
            <geom type="capsule" size="0.01" fromto="0 0 0 0 0 -0.2"/>
            <geom name="RL" type="sphere" size="0.023" pos="0 0 -0.213"/>
            <site name="RL" pos="0 0 -0.213" size="0.023"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position class="abduction" name="FR_hip" joint="FR_hip_joint"/>
    <position class="hip" name="FR_thigh" joint="FR_thigh_joint"/>
    <position class="knee" name="FR_calf" joint="FR_calf_joint"/>
    <position class="abduction" name="FL_hip" joint="FL_hip_joint"/>
    <position class="hip" name="FL_thigh" joint="FL_thigh_joint"/>
    <position class="knee" name="FL_calf" joint="FL_calf_joint"/>
    <position class="abduction" name="RR_hip" joint="RR_hip_joint"/>
    <position class="hip" name="RR_thigh" joint="RR_thigh_joint"/>
    <position class="knee" name="RR_calf" joint="RR_calf_joint"/>
    <position class="abduction" name="RL_hip" joint="RL_hip_joint"/>
    <position class="hip" name="RL_thigh" joint="RL_thigh_joint"/>
    <position class="knee" name="RL_calf" joint="RL_calf_joint"/>
  </actuator>
  <keyframe>
    <key name="home" qpos="0 0 0.27 1 0 0 0 0 0.9 -1.8 0 0.9 -1.8 0 0.9 -1.8 0 0.9 -1.8"
      ctrl="0 0.9 -1.8 0 0.9 -1.8 0 0.9 -1.8 0 0.9 -1.8"/>
  </keyframe>
</mujoco>
