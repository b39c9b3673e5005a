"""Writes examples/robots/quadruped3.{xml,urdf}: one robot, written twice from the values below (run from the repo root)."""

TRUNK = dict(mass=30.0, size=(0.6, 0.3, 0.15))
HIP_M, HIP_R = 0.3, 0.03
SEG_M, SEG_L, SEG_R = 0.7, 0.2, 0.02
FOOT_R = 0.02
LEGS = [("fl", 0.25, 0.2), ("fr", 0.25, -0.2), ("rl", -0.25, 0.2), ("rr", -0.25, -0.2)]
a, b, c = TRUNK["size"]
m = TRUNK["mass"]
TI = (m / 12 * (b * b + c * c), m / 12 * (a * a + c * c), m / 12 * (a * a + b * b))
HI = 0.4 * HIP_M * HIP_R**2
ST = SEG_M * (3 * SEG_R**2 + SEG_L**2) / 12
SA = 0.5 * SEG_M * SEG_R**2
RANGES = {"abd": (-0.6, 0.6), "hip": (-1.6, 1.6), "knee": (-2.6, 0.4)}
g = lambda x: f"{x:.9g}"


def mjcf():
    L = [
        "<!-- A mammal-like quadruped with three-joint legs (hip abduction, hip flexion, knee), written for",
        "     legsim's robot import. The same robot is examples/robots/quadruped3.urdf. SI units, radians;",
        "     x forward, z up. Legs: fl, fr, rl, rr = legsim's legs 1-4. -->",
        '<mujoco model="quadruped3">',
        '  <compiler angle="radian" autolimits="true"/>',
        '  <option timestep="0.002"/>',
        "  <worldbody>",
        '    <geom name="floor" type="plane" size="5 5 0.1"/>',
        '    <body name="trunk" pos="0 0 0.5">',
        '      <freejoint name="root"/>',
        f'      <inertial pos="0 0 0" mass="{g(m)}" fullinertia="{g(TI[0])} {g(TI[1])} {g(TI[2])} 0 0 0"/>',
        f'      <geom name="trunk_box" type="box" size="{g(a / 2)} {g(b / 2)} {g(c / 2)}" rgba="0.3 0.45 0.75 1"/>',
    ]
    for n, x, y in LEGS:
        L += [
            f'      <body name="{n}_hip" pos="{g(x)} {g(y)} 0">',
            f'        <joint name="{n}_abduction" axis="1 0 0" range="{g(RANGES["abd"][0])} {g(RANGES["abd"][1])}" actuatorfrcrange="-100 100"/>',
            f'        <inertial pos="0 0 0" mass="{g(HIP_M)}" fullinertia="{g(HI)} {g(HI)} {g(HI)} 0 0 0"/>',
            f'        <geom name="{n}_hip_geom" type="sphere" size="{g(HIP_R)}" rgba="0.6 0.6 0.65 1"/>',
            f'        <body name="{n}_thigh">',
            f'          <joint name="{n}_hip_flexion" axis="0 -1 0" range="{g(RANGES["hip"][0])} {g(RANGES["hip"][1])}" actuatorfrcrange="-100 100"/>',
            f'          <inertial pos="0 0 {g(-SEG_L / 2)}" mass="{g(SEG_M)}" fullinertia="{g(ST)} {g(ST)} {g(SA)} 0 0 0"/>',
            f'          <geom name="{n}_thigh_geom" type="cylinder" fromto="0 0 0 0 0 {g(-SEG_L)}" size="{g(SEG_R)}" rgba="0.75 0.75 0.78 1"/>',
            f'          <body name="{n}_shank" pos="0 0 {g(-SEG_L)}">',
            f'            <joint name="{n}_knee" axis="0 -1 0" range="{g(RANGES["knee"][0])} {g(RANGES["knee"][1])}" actuatorfrcrange="-100 100"/>',
            f'            <inertial pos="0 0 {g(-SEG_L / 2)}" mass="{g(SEG_M)}" fullinertia="{g(ST)} {g(ST)} {g(SA)} 0 0 0"/>',
            f'            <geom name="{n}_shank_geom" type="cylinder" fromto="0 0 0 0 0 {g(-SEG_L)}" size="{g(SEG_R)}" rgba="0.65 0.65 0.7 1"/>',
            f'            <geom name="{n}_foot_geom" type="sphere" pos="0 0 {g(-SEG_L)}" size="{g(FOOT_R)}" rgba="0.3 0.3 0.3 1"/>',
            f'            <site name="{n}_foot" pos="0 0 {g(-SEG_L)}" size="{g(FOOT_R)}"/>',
            "          </body>",
            "        </body>",
            "      </body>",
        ]
    L += ["    </body>", "  </worldbody>", "  <actuator>"]
    for n, *_ in LEGS:
        for j in ("abduction", "hip_flexion", "knee"):
            L.append(f'    <position name="{n}_{j}_servo" joint="{n}_{j}" kp="600" kv="15" forcerange="-100 100"/>')
    L += ["  </actuator>", "</mujoco>", ""]
    return "\n".join(L)


def inertial(mass, z, ixx, iyy, izz, ind):
    p = " " * ind
    return [
        f"{p}<inertial>",
        f'{p}  <origin xyz="0 0 {g(z)}" rpy="0 0 0"/>',
        f'{p}  <mass value="{g(mass)}"/>',
        f'{p}  <inertia ixx="{g(ixx)}" ixy="0" ixz="0" iyy="{g(iyy)}" iyz="0" izz="{g(izz)}"/>',
        f"{p}</inertial>",
    ]


def urdf():
    L = [
        '<?xml version="1.0"?>',
        "<!-- A mammal-like quadruped with three-joint legs (hip abduction, hip flexion, knee), written for",
        "     legsim's robot import: the robot of examples/robots/quadruped3.xml, link for body. SI units, radians;",
        '     x forward, z up. Legs: fl, fr, rl, rr = legsim\'s legs 1-4. The floating joint from the "world" link',
        "     makes the trunk free in MuJoCo's URDF compiler. -->",
        '<robot name="quadruped3">',
        '  <link name="world"/>',
        '  <joint name="root" type="floating">',
        '    <parent link="world"/>',
        '    <child link="trunk"/>',
        '    <origin xyz="0 0 0.5" rpy="0 0 0"/>',
        "  </joint>",
        '  <link name="trunk">',
    ]
    L += inertial(m, 0, *TI, 4)
    L += [
        "    <collision>",
        f'      <geometry><box size="{g(a)} {g(b)} {g(c)}"/></geometry>',
        "    </collision>",
        "  </link>",
    ]
    for n, x, y in LEGS:
        for j, parent, child, origin, axis, lo_hi in (
            ("abduction", "trunk", f"{n}_hip", f"{g(x)} {g(y)} 0", "1 0 0", RANGES["abd"]),
            ("hip_flexion", f"{n}_hip", f"{n}_thigh", "0 0 0", "0 -1 0", RANGES["hip"]),
            ("knee", f"{n}_thigh", f"{n}_shank", f"0 0 {g(-SEG_L)}", "0 -1 0", RANGES["knee"]),
        ):
            L += [
                f'  <joint name="{n}_{j}" type="revolute">',
                f'    <parent link="{parent}"/>',
                f'    <child link="{child}"/>',
                f'    <origin xyz="{origin}" rpy="0 0 0"/>',
                f'    <axis xyz="{axis}"/>',
                f'    <limit lower="{g(lo_hi[0])}" upper="{g(lo_hi[1])}" effort="100" velocity="30"/>',
                "  </joint>",
            ]
        L += (
            [f'  <link name="{n}_hip">']
            + inertial(HIP_M, 0, HI, HI, HI, 4)
            + [
                "    <collision>",
                f'      <geometry><sphere radius="{g(HIP_R)}"/></geometry>',
                "    </collision>",
                "  </link>",
            ]
        )
        for seg in ("thigh", "shank"):
            L += (
                [f'  <link name="{n}_{seg}">']
                + inertial(SEG_M, -SEG_L / 2, ST, ST, SA, 4)
                + [
                    "    <collision>",
                    f'      <origin xyz="0 0 {g(-SEG_L / 2)}" rpy="0 0 0"/>',
                    f'      <geometry><cylinder radius="{g(SEG_R)}" length="{g(SEG_L)}"/></geometry>',
                    "    </collision>",
                ]
            )
            if seg == "shank":
                L += [
                    "    <collision>",
                    f'      <origin xyz="0 0 {g(-SEG_L)}" rpy="0 0 0"/>',
                    f'      <geometry><sphere radius="{g(FOOT_R)}"/></geometry>',
                    "    </collision>",
                ]
            L += ["  </link>"]
    L += ["</robot>", ""]
    return "\n".join(L)


open("examples/robots/quadruped3.xml", "w").write(mjcf())
open("examples/robots/quadruped3.urdf", "w").write(urdf())
