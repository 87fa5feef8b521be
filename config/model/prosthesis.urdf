<?xml version="1.0"?>
<!--
  Prosthesis subsystem of the stance project: a planar powered knee–ankle transfemoral
  prosthesis worn by a representative user of height H = 1.70 m and body mass M = 62 kg.

  Loaded by shared/model (stance-model) as Model<5>. The model PREPENDS a planar floating
  base (x prismatic, z prismatic, pitch revolute about -y) to the root link `thigh`, so
  q = [base x, base z, base pitch, knee, ankle]. Nothing in this file describes that base.

  Frames and signs (world: x forward, y left, z up; every link frame has the same axes as the
  world when all joint angles are zero and the thigh is vertical):
  - `thigh` (root link, the floating base): the residual thigh plus the socket and the knee
    actuator housing rigidly attached to it. Its frame origin is the hip joint centre, so the
    base coordinates (x, z) are the hip position and base pitch is the thigh angle from the
    vertical, positive when the knee moves forward (hip flexion).
  - knee axis = +y. The shank hangs along -z from the knee; a positive rotation about +y
    takes the ankle end (0, 0, -l) to (-l sin q, 0, -l cos q), i.e. backwards: knee flexion
    is positive.
  - ankle axis = -y. The foot points along +x from the ankle; a positive rotation about -y
    takes the toe (l, 0, 0) to (l cos q, 0, l sin q), i.e. the toe goes up: dorsiflexion is
    positive.
  - `socket` (fixed to thigh): the distal end of the socket, where the pyramid adapter and a
    socket load cell sit; `heel` and `toe` (fixed to foot): the contact points on the sole.

  Sources:
  [W] D. A. Winter, Biomechanics and Motor Control of Human Movement, 4th ed., Wiley 2009,
      Table 4.1 (segment mass fractions, centre-of-mass locations, radii of gyration) and
      Fig. 4.1 (segment lengths as fractions of H).
  [V] Vanderbilt powered knee–ankle prosthesis (Sup, Bohara, Goldfarb, IJRR 2008;
      Lawson et al., IEEE RAM 2014) and [U] Utah Bionic Leg (Tran, Gabert, Hood, Lenzi,
      Science Robotics 2022), the designs behind the representative figures used here
      (project issue 3): a powered knee or ankle unit of about 1.5–2 kg, knee torque limits
      of 60–100 N·m, ankle torque limits of 100–150 N·m. The exact masses below are
      ASSUMPTIONS inside those ranges, not the data of one device.

  Winter's numbers for this user:
    thigh length 0.245 H = 0.4165 m, thigh mass 0.100 M = 6.2 kg,
    thigh CoM 0.433 of the length from the proximal end, radius of gyration 0.323 of the length;
    leg (knee to ankle) 0.246 H = 0.4182 m; ankle height 0.039 H = 0.0663 m;
    foot length 0.152 H = 0.2584 m.

  Inertia tensors are about the link's centre of mass in the link frame (URDF convention).
  Only the mass, the x/z position of the CoM and Iyy shape motion in the sagittal plane; the
  other tensor entries are physically plausible values kept so that the file is a valid 3-D
  model (e.g. for Pinocchio, which checks the same planar quantities).
-->
<robot name="stance_prosthesis">

  <!-- Residual thigh. ASSUMPTION: a mid-length transfemoral amputation leaves half the thigh:
       length 0.5 x 0.4165 = 0.2083 m and half the thigh mass, 0.5 x 6.2 = 3.1 kg (the
       proximal half of the thigh holds more than half its mass, residual-limb atrophy takes
       some of it back; half is the usual round assumption). Winter's proportions are applied
       to the residual segment: CoM 0.433 x 0.2083 = 0.0902 m below the hip, radius of gyration
       0.323 x 0.2083 = 0.0673 m, Iyy = 3.1 x 0.0673^2 = 0.01404 kg m^2. Ixx = Iyy (round
       section), Izz about the long axis ASSUMED 0.004 kg m^2. -->
  <link name="thigh">
    <inertial>
      <origin xyz="0 0 -0.0902" rpy="0 0 0"/>
      <mass value="3.1"/>
      <inertia ixx="0.01404" ixy="0" ixz="0" iyy="0.01404" iyz="0" izz="0.004"/>
    </inertial>
  </link>

  <!-- Socket, merged into the thigh body by the fixed joint (as Pinocchio does). ASSUMPTION:
       laminated socket with liner and pyramid adapter, 0.8 kg (within the 0.5–1 kg range of
       transfemoral sockets). The link frame is at the socket's distal end, 0.24 m below the
       hip (end of the 0.208 m residual limb plus the socket bottom and adapter); the CoM is
       0.07 m above that, around the distal residual limb. Iyy = 0.8 x 0.07^2 = 0.0039 kg m^2
       (thin shell of ~0.07 m radius of gyration), Izz ASSUMED 0.0015 kg m^2. -->
  <link name="socket">
    <inertial>
      <origin xyz="0 0 0.07" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0039" ixy="0" ixz="0" iyy="0.0039" iyz="0" izz="0.0015"/>
    </inertial>
  </link>
  <joint name="socket_mount" type="fixed">
    <parent link="thigh"/>
    <child link="socket"/>
    <origin xyz="0 0 -0.24" rpy="0 0 0"/>
  </joint>

  <!-- Knee unit (motor, transmission, electronics), 1.7 kg [V, U: 1.5–2 kg]. ASSUMPTION: its
       housing sits on the thigh side of the knee axis, between the socket adapter (0.24 m)
       and the knee axis (0.4165 m below the hip), so it moves with the socket; the link frame
       is on the knee axis and the CoM 0.0665 m above it (middle of that 0.18 m housing).
       Inertia of a solid cylinder of length 0.18 m and radius 0.045 m:
       Iyy = Ixx = m (3 r^2 + l^2) / 12 = 0.00545 kg m^2, Izz = m r^2 / 2 = 0.00172 kg m^2. -->
  <link name="knee_unit">
    <inertial>
      <origin xyz="0 0 0.0665" rpy="0 0 0"/>
      <mass value="1.7"/>
      <inertia ixx="0.00545" ixy="0" ixz="0" iyy="0.00545" iyz="0" izz="0.00172"/>
    </inertial>
  </link>
  <joint name="knee_unit_mount" type="fixed">
    <parent link="thigh"/>
    <child link="knee_unit"/>
    <origin xyz="0 0 -0.4165" rpy="0 0 0"/>
  </joint>

  <!-- Shank: pylon, ankle actuator and electronics, 1.8 kg [V, U: 1.5–2 kg]. Frame on the
       knee axis. ASSUMPTION: CoM 0.40 of the 0.4182 m leg length below the knee (0.1673 m;
       the ankle actuator is mounted high on the shank to keep the distal mass small) and
       Winter's leg radius of gyration 0.302 of the length: k = 0.1263 m,
       Iyy = Ixx = 1.8 x 0.1263^2 = 0.02871 kg m^2; Izz ASSUMED 0.0025 kg m^2. -->
  <link name="shank">
    <inertial>
      <origin xyz="0 0 -0.1673" rpy="0 0 0"/>
      <mass value="1.8"/>
      <inertia ixx="0.02871" ixy="0" ixz="0" iyy="0.02871" iyz="0" izz="0.0025"/>
    </inertial>
  </link>
  <!-- Knee: 0.4165 m (Winter's thigh length) below the hip, so the prosthetic knee is level
       with the sound knee. Axis +y = flexion positive (see the header). Range 0 (full
       extension, mechanical stop) to 120 deg flexion; torque limit 80 N m [V, U: 60–100 N m
       peak]; speed limit 10 rad/s (level-walking swing peaks are ~7 rad/s). -->
  <joint name="knee" type="revolute">
    <parent link="thigh"/>
    <child link="shank"/>
    <origin xyz="0 0 -0.4165" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="2.0944" effort="80" velocity="10"/>
  </joint>

  <!-- Foot: carbon-fibre prosthetic foot with foot shell and shoe. ASSUMPTION: 0.6 kg (the
       anatomical foot of [W] would be 0.0145 M = 0.9 kg). Frame on the ankle axis. The sole
       is at the ankle height 0.0663 m below the axis; ASSUMPTION: the ankle axis lies at 25 %
       of the 0.2584 m foot length from the heel, so the heel is 0.0646 m behind and the toe
       0.1938 m ahead of it. CoM at the middle of the foot (x = 0.0646 m) and half the ankle
       height (z = -0.0332 m). Inertia of a box of 0.2584 x 0.09 x 0.0663 m:
       Iyy = m (l^2 + h^2) / 12 = 0.00356, Ixx = m (w^2 + h^2) / 12 = 0.000625,
       Izz = m (l^2 + w^2) / 12 = 0.00374 kg m^2; ixz = 0.0002 kg m^2 ASSUMED for the
       asymmetric keel (it does not enter sagittal-plane motion). -->
  <link name="foot">
    <inertial>
      <origin xyz="0.0646 0 -0.0332" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.000625" ixy="0" ixz="0.0002" iyy="0.00356" iyz="0" izz="0.00374"/>
    </inertial>
  </link>
  <!-- Ankle: 0.4182 m (Winter's leg length) below the knee. Axis -y = dorsiflexion positive
       (see the header). Range 30 deg plantarflexion to 20 deg dorsiflexion; torque limit
       120 N m [V, U: 100–150 N m peak]; speed limit 8 rad/s. -->
  <joint name="ankle" type="revolute">
    <parent link="shank"/>
    <child link="foot"/>
    <origin xyz="0 0 -0.4182" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.5236" upper="0.3491" effort="120" velocity="8"/>
  </joint>

  <!-- Contact points on the sole (massless frames). -->
  <link name="heel"/>
  <joint name="heel_point" type="fixed">
    <parent link="foot"/>
    <child link="heel"/>
    <origin xyz="-0.0646 0 -0.0663" rpy="0 0 0"/>
  </joint>
  <link name="toe"/>
  <joint name="toe_point" type="fixed">
    <parent link="foot"/>
    <child link="toe"/>
    <origin xyz="0.1938 0 -0.0663" rpy="0 0 0"/>
  </joint>

</robot>
