<?xml version="1.0"?>
<!--
  HERMIES-III (Reister et al., ORNL 1993): platform with two steerable drive wheels and a
  7-DOF CESARm-like S-R-S arm. Dimensions are surfmap's choice (the paper gives none), picked
  so that the paper's home pose is reached with the elbow bent ~67 deg, the wrist pitched
  ~51 deg and every joint well inside its limits.

  Frames (fixed conventions, other modules depend on them):
    platform  root; origin on the floor midway between the drive wheels, x forward, z up.
    arm_base  arm frame A: at platform (B = 0.574, 0, 0.75) m, rotated 180 deg about z
              (paper eqs 1-3). The arm chain is extracted from arm_base to hand.
    hand      tip frame H: the range sensor's beam is along +x_H.
  Planar arm configuration (paper): (x_b, y_b) = hand position in A,
    theta_b = atan2(beam_y, beam_x) - pi/2  (theta_b = pi/2: beam along -x_A = platform +x).

  Arm geometry (consecutive joint axes intersect; zero joints = arm straight up, singular):
    joint1 yaw (z) at the base, shoulder pitch axis 0.20 m above it,
    upper arm 0.55 m (roll joint3 halfway), forearm 0.55 m (roll joint5 halfway),
    wrist centre (joint6) to hand 0.20 m (roll joint7 0.10 m from the wrist centre).
    Reach from the shoulder: 1.30 m.

  Home (paper): (x_b, y_b, theta_b) = (-0.880, -0.356, pi/2), z_b = -0.30 m (hand at 0.45 m
  above the floor, mid-height of a 0.851 m barrel), R_AH = Rz(pi): beam horizontal along -x_A,
  z_H up. Home joint values (rad), found once by numerical IK (also ArmKinematics::homeJoints):
    joint1 -2.239106516908   joint2  1.708668707669   joint3 -0.665438216458
    joint4  1.173418686476   joint5  1.027802281201   joint6 -0.898756925409
    joint7  0.167089957714
  (elbow 67 deg, wrist pitch -51 deg; smallest Jacobian singular value 0.22).
-->
<robot name="hermies3">
  <!-- ===================== platform (documentation of the wheel geometry) ================ -->
  <link name="platform">
    <inertial>
      <origin xyz="0 0 0.4"/>
      <mass value="450.0"/>
      <inertia ixx="60.0" ixy="0" ixz="0" iyy="60.0" iyz="0" izz="70.0"/>
    </inertial>
  </link>

  <!-- Two independently driven and steerable wheels at platform (0, +-0.38) m,
       radius 0.15 m, width 0.08 m: steer about z, drive about the wheel axle (y). -->
  <joint name="left_steer" type="continuous">
    <parent link="platform"/>
    <child link="left_steer_link"/>
    <origin xyz="0 0.38 0.15" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="left_steer_link"/>
  <joint name="left_drive" type="continuous">
    <parent link="left_steer_link"/>
    <child link="left_wheel"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="left_wheel">
    <inertial>
      <mass value="8.0"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.09" iyz="0" izz="0.05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.15" length="0.08"/></geometry>
    </visual>
  </link>

  <joint name="right_steer" type="continuous">
    <parent link="platform"/>
    <child link="right_steer_link"/>
    <origin xyz="0 -0.38 0.15" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="right_steer_link"/>
  <joint name="right_drive" type="continuous">
    <parent link="right_steer_link"/>
    <child link="right_wheel"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="right_wheel">
    <inertial>
      <mass value="8.0"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.09" iyz="0" izz="0.05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.15" length="0.08"/></geometry>
    </visual>
  </link>

  <!-- ===================== arm: arm_base ... hand ======================================== -->
  <joint name="arm_mount" type="fixed">
    <parent link="platform"/>
    <child link="arm_base"/>
    <origin xyz="0.574 0 0.75" rpy="0 0 3.141592653589793"/>
  </joint>
  <link name="arm_base">
    <inertial>
      <origin xyz="0 0 0.05"/>
      <mass value="12.0"/>
      <inertia ixx="0.08" ixy="0" ixz="0" iyy="0.08" iyz="0" izz="0.06"/>
    </inertial>
  </link>

  <joint name="joint1" type="revolute">  <!-- base yaw -->
    <parent link="arm_base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967" upper="2.967" velocity="1.5" effort="300"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.1"/>
      <mass value="10.0"/>
      <inertia ixx="0.06" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.04"/>
    </inertial>
  </link>

  <joint name="joint2" type="revolute">  <!-- shoulder pitch -->
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.20" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.269" upper="2.269" velocity="1.5" effort="300"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0 0 0.14"/>
      <mass value="8.0"/>
      <inertia ixx="0.06" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.02"/>
    </inertial>
  </link>

  <joint name="joint3" type="revolute">  <!-- upper-arm roll -->
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0 0.275" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967" upper="2.967" velocity="1.8" effort="150"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0 0 0.14"/>
      <mass value="6.0"/>
      <inertia ixx="0.045" ixy="0" ixz="0" iyy="0.045" iyz="0" izz="0.015"/>
    </inertial>
  </link>

  <joint name="joint4" type="revolute">  <!-- elbow pitch -->
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0 0 0.275" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.356" upper="2.356" velocity="1.8" effort="150"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0 0 0.14"/>
      <mass value="4.0"/>
      <inertia ixx="0.03" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.008"/>
    </inertial>
  </link>

  <joint name="joint5" type="revolute">  <!-- forearm roll -->
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0.275" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967" upper="2.967" velocity="2.5" effort="60"/>
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="0 0 0.14"/>
      <mass value="3.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.005"/>
    </inertial>
  </link>

  <joint name="joint6" type="revolute">  <!-- wrist pitch (wrist centre) -->
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0.275" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.094" upper="2.094" velocity="2.5" effort="60"/>
  </joint>
  <link name="link6">
    <inertial>
      <origin xyz="0 0 0.05"/>
      <mass value="1.5"/>
      <inertia ixx="0.003" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.002"/>
    </inertial>
  </link>

  <joint name="joint7" type="revolute">  <!-- wrist roll, about the beam -->
    <parent link="link6"/>
    <child link="link7"/>
    <origin xyz="0 0 0.10" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967" upper="2.967" velocity="2.5" effort="30"/>
  </joint>
  <link name="link7">
    <inertial>
      <origin xyz="0 0 0.05"/>
      <mass value="1.0"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/>
    </inertial>
  </link>

  <!-- The hand frame turns link7's z (the roll axis) into the beam axis +x_H;
       at zero joints z_H = -x_link7. -->
  <joint name="hand_joint" type="fixed">
    <parent link="link7"/>
    <child link="hand"/>
    <origin xyz="0 0 0.10" rpy="0 -1.5707963267948966 0"/>
  </joint>
  <link name="hand">
    <inertial>
      <origin xyz="0.03 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0005"/>
    </inertial>
  </link>
</robot>
