<?xml version="1.0"?>
<!-- Parametric hexapod of dcgait. Render with dcgait.robot.render_urdf (or
     scripts/generate_urdf.py); every argument is passed in from dcgait/robot.py, so the
     defaults below are those of the "normal" preset.
     Masses come from the shapes and a density; inertias are those of the shapes about
     their centres, written in the link frame (cylinders along x or z, no rotated frames). -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="$(arg name)">
  <xacro:arg name="name" default="hexapod"/>
  <xacro:arg name="body_x" default="0.14"/>
  <xacro:arg name="body_y" default="0.26"/>
  <xacro:arg name="body_z" default="0.04"/>
  <xacro:arg name="body_density" default="600.0"/>
  <xacro:arg name="leg_density" default="1200.0"/>
  <xacro:arg name="leg_radius" default="0.01"/>
  <xacro:arg name="foot_radius" default="0.012"/>
  <xacro:arg name="foot_friction" default="1.0"/>
  <xacro:arg name="velocity" default="8.0"/>
  <!-- Per joint: a failed joint (dcgait.robot.JointFault) is locked (lower = upper) or
       weak (a fraction of the effort); dcgait.robot passes every one.   -->
  <xacro:arg name="coxa_lower0" default="-0.8"/> <xacro:arg name="coxa_upper0" default="0.8"/> <xacro:arg name="coxa_effort0" default="3.0"/>
  <xacro:arg name="femur_lower0" default="-1.2"/> <xacro:arg name="femur_upper0" default="1.2"/> <xacro:arg name="femur_effort0" default="3.0"/>
  <xacro:arg name="tibia_lower0" default="-1.6"/> <xacro:arg name="tibia_upper0" default="1.6"/> <xacro:arg name="tibia_effort0" default="3.0"/>
  <xacro:arg name="coxa_lower1" default="-0.8"/> <xacro:arg name="coxa_upper1" default="0.8"/> <xacro:arg name="coxa_effort1" default="3.0"/>
  <xacro:arg name="femur_lower1" default="-1.2"/> <xacro:arg name="femur_upper1" default="1.2"/> <xacro:arg name="femur_effort1" default="3.0"/>
  <xacro:arg name="tibia_lower1" default="-1.6"/> <xacro:arg name="tibia_upper1" default="1.6"/> <xacro:arg name="tibia_effort1" default="3.0"/>
  <xacro:arg name="coxa_lower2" default="-0.8"/> <xacro:arg name="coxa_upper2" default="0.8"/> <xacro:arg name="coxa_effort2" default="3.0"/>
  <xacro:arg name="femur_lower2" default="-1.2"/> <xacro:arg name="femur_upper2" default="1.2"/> <xacro:arg name="femur_effort2" default="3.0"/>
  <xacro:arg name="tibia_lower2" default="-1.6"/> <xacro:arg name="tibia_upper2" default="1.6"/> <xacro:arg name="tibia_effort2" default="3.0"/>
  <xacro:arg name="coxa_lower3" default="-0.8"/> <xacro:arg name="coxa_upper3" default="0.8"/> <xacro:arg name="coxa_effort3" default="3.0"/>
  <xacro:arg name="femur_lower3" default="-1.2"/> <xacro:arg name="femur_upper3" default="1.2"/> <xacro:arg name="femur_effort3" default="3.0"/>
  <xacro:arg name="tibia_lower3" default="-1.6"/> <xacro:arg name="tibia_upper3" default="1.6"/> <xacro:arg name="tibia_effort3" default="3.0"/>
  <xacro:arg name="coxa_lower4" default="-0.8"/> <xacro:arg name="coxa_upper4" default="0.8"/> <xacro:arg name="coxa_effort4" default="3.0"/>
  <xacro:arg name="femur_lower4" default="-1.2"/> <xacro:arg name="femur_upper4" default="1.2"/> <xacro:arg name="femur_effort4" default="3.0"/>
  <xacro:arg name="tibia_lower4" default="-1.6"/> <xacro:arg name="tibia_upper4" default="1.6"/> <xacro:arg name="tibia_effort4" default="3.0"/>
  <xacro:arg name="coxa_lower5" default="-0.8"/> <xacro:arg name="coxa_upper5" default="0.8"/> <xacro:arg name="coxa_effort5" default="3.0"/>
  <xacro:arg name="femur_lower5" default="-1.2"/> <xacro:arg name="femur_upper5" default="1.2"/> <xacro:arg name="femur_effort5" default="3.0"/>
  <xacro:arg name="tibia_lower5" default="-1.6"/> <xacro:arg name="tibia_upper5" default="1.6"/> <xacro:arg name="tibia_effort5" default="3.0"/>
  <!-- Per leg: a missing leg (dcgait.robot.JointFault missing) keeps only its coxa stump. -->
  <xacro:arg name="present0" default="true"/> <xacro:arg name="present1" default="true"/> <xacro:arg name="present2" default="true"/>
  <xacro:arg name="present3" default="true"/> <xacro:arg name="present4" default="true"/> <xacro:arg name="present5" default="true"/>
  <xacro:arg name="coxa0" default="0.05"/> <xacro:arg name="femur0" default="0.0191"/> <xacro:arg name="tibia0" default="0.1206"/>
  <xacro:arg name="coxa1" default="0.05"/> <xacro:arg name="femur1" default="0.0191"/> <xacro:arg name="tibia1" default="0.1206"/>
  <xacro:arg name="coxa2" default="0.05"/> <xacro:arg name="femur2" default="0.0191"/> <xacro:arg name="tibia2" default="0.1206"/>
  <xacro:arg name="coxa3" default="0.05"/> <xacro:arg name="femur3" default="0.0191"/> <xacro:arg name="tibia3" default="0.1206"/>
  <xacro:arg name="coxa4" default="0.05"/> <xacro:arg name="femur4" default="0.0191"/> <xacro:arg name="tibia4" default="0.1206"/>
  <xacro:arg name="coxa5" default="0.05"/> <xacro:arg name="femur5" default="0.0191"/> <xacro:arg name="tibia5" default="0.1206"/>
  <xacro:arg name="mount_x0" default="-0.07"/> <xacro:arg name="mount_y0" default="0.11"/> <xacro:arg name="mount_yaw0" default="2.6179938779914944"/>
  <xacro:arg name="mount_x1" default="-0.07"/> <xacro:arg name="mount_y1" default="0.0"/> <xacro:arg name="mount_yaw1" default="3.141592653589793"/>
  <xacro:arg name="mount_x2" default="-0.07"/> <xacro:arg name="mount_y2" default="-0.11"/> <xacro:arg name="mount_yaw2" default="3.6651914291880923"/>
  <xacro:arg name="mount_x3" default="0.07"/> <xacro:arg name="mount_y3" default="0.11"/> <xacro:arg name="mount_yaw3" default="0.5235987755982988"/>
  <xacro:arg name="mount_x4" default="0.07"/> <xacro:arg name="mount_y4" default="0.0"/> <xacro:arg name="mount_yaw4" default="0.0"/>
  <xacro:arg name="mount_x5" default="0.07"/> <xacro:arg name="mount_y5" default="-0.11"/> <xacro:arg name="mount_yaw5" default="-0.5235987755982988"/>

  <xacro:property name="r" value="$(arg leg_radius)"/>
  <xacro:property name="rho" value="$(arg leg_density)"/>

  <!-- Solid box of size (sx, sy, sz) centred on the link origin. -->
  <xacro:macro name="box_inertial" params="sx sy sz density">
    <xacro:property name="m" value="${density * sx * sy * sz}"/>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="${m}"/>
      <inertia ixx="${m * (sy**2 + sz**2) / 12}" ixy="0" ixz="0"
               iyy="${m * (sx**2 + sz**2) / 12}" iyz="0" izz="${m * (sx**2 + sy**2) / 12}"/>
    </inertial>
  </xacro:macro>

  <!-- A link that is a cylinder of length L from the origin along +x (horizontal links). -->
  <xacro:macro name="x_link" params="name L">
    <xacro:property name="m" value="${rho * pi * r**2 * L}"/>
    <link name="${name}">
      <inertial>
        <origin xyz="${L / 2} 0 0" rpy="0 0 0"/>
        <mass value="${m}"/>
        <inertia ixx="${m * r**2 / 2}" ixy="0" ixz="0"
                 iyy="${m * (3 * r**2 + L**2) / 12}" iyz="0" izz="${m * (3 * r**2 + L**2) / 12}"/>
      </inertial>
      <visual>
        <origin xyz="${L / 2} 0 0" rpy="0 ${pi / 2} 0"/>
        <geometry><cylinder radius="${r}" length="${L}"/></geometry>
      </visual>
      <collision>
        <origin xyz="${L / 2} 0 0" rpy="0 ${pi / 2} 0"/>
        <geometry><cylinder radius="${r}" length="${L}"/></geometry>
      </collision>
    </link>
  </xacro:macro>

  <xacro:macro name="leg" params="i">
    <xacro:property name="coxa" value="$(arg coxa${i})"/>
    <xacro:property name="femur" value="$(arg femur${i})"/>
    <xacro:property name="tibia" value="$(arg tibia${i})"/>
    <xacro:property name="rf" value="$(arg foot_radius)"/>
    <!-- the tibia cylinder ends where the foot sphere begins -->
    <xacro:property name="shank" value="${max(tibia - 2 * rf, 0.002)}"/>
    <xacro:property name="m_shank" value="${rho * pi * r**2 * shank}"/>
    <xacro:property name="m_foot" value="${rho * 4 / 3 * pi * rf**3}"/>

    <joint name="leg${i}_coxa" type="revolute">
      <parent link="base"/>
      <child link="leg${i}_coxa_link"/>
      <origin xyz="$(arg mount_x${i}) $(arg mount_y${i}) 0" rpy="0 0 $(arg mount_yaw${i})"/>
      <axis xyz="0 0 1"/>
      <limit lower="$(arg coxa_lower${i})" upper="$(arg coxa_upper${i})" effort="$(arg coxa_effort${i})" velocity="$(arg velocity)"/>
    </joint>
    <xacro:x_link name="leg${i}_coxa_link" L="${coxa}"/>

    <xacro:if value="$(arg present${i})">
    <joint name="leg${i}_femur" type="revolute">
      <parent link="leg${i}_coxa_link"/>
      <child link="leg${i}_femur_link"/>
      <origin xyz="${coxa} 0 0" rpy="0 0 0"/>
      <axis xyz="0 -1 0"/>
      <limit lower="$(arg femur_lower${i})" upper="$(arg femur_upper${i})" effort="$(arg femur_effort${i})" velocity="$(arg velocity)"/>
    </joint>
    <xacro:x_link name="leg${i}_femur_link" L="${femur}"/>

    <joint name="leg${i}_tibia" type="revolute">
      <parent link="leg${i}_femur_link"/>
      <child link="leg${i}_tibia_link"/>
      <origin xyz="${femur} 0 0" rpy="0 0 0"/>
      <axis xyz="0 -1 0"/>
      <limit lower="$(arg tibia_lower${i})" upper="$(arg tibia_upper${i})" effort="$(arg tibia_effort${i})" velocity="$(arg velocity)"/>
    </joint>
    <link name="leg${i}_tibia_link">
      <inertial>
        <origin xyz="0 0 ${-shank / 2}" rpy="0 0 0"/>
        <mass value="${m_shank}"/>
        <inertia ixx="${m_shank * (3 * r**2 + shank**2) / 12}" ixy="0" ixz="0"
                 iyy="${m_shank * (3 * r**2 + shank**2) / 12}" iyz="0" izz="${m_shank * r**2 / 2}"/>
      </inertial>
      <visual>
        <origin xyz="0 0 ${-shank / 2}" rpy="0 0 0"/>
        <geometry><cylinder radius="${r}" length="${shank}"/></geometry>
      </visual>
      <collision>
        <origin xyz="0 0 ${-shank / 2}" rpy="0 0 0"/>
        <geometry><cylinder radius="${r}" length="${shank}"/></geometry>
      </collision>
    </link>

    <!-- The foot link's origin is the foot tip; the sphere sits just above it. -->
    <joint name="leg${i}_foot_joint" type="fixed">
      <parent link="leg${i}_tibia_link"/>
      <child link="leg${i}_foot"/>
      <origin xyz="0 0 ${-tibia}" rpy="0 0 0"/>
    </joint>
    <link name="leg${i}_foot">
      <contact><lateral_friction value="$(arg foot_friction)"/></contact>
      <inertial>
        <origin xyz="0 0 ${rf}" rpy="0 0 0"/>
        <mass value="${m_foot}"/>
        <inertia ixx="${2 * m_foot * rf**2 / 5}" ixy="0" ixz="0"
                 iyy="${2 * m_foot * rf**2 / 5}" iyz="0" izz="${2 * m_foot * rf**2 / 5}"/>
      </inertial>
      <visual>
        <origin xyz="0 0 ${rf}" rpy="0 0 0"/>
        <geometry><sphere radius="${rf}"/></geometry>
      </visual>
      <collision>
        <origin xyz="0 0 ${rf}" rpy="0 0 0"/>
        <geometry><sphere radius="${rf}"/></geometry>
      </collision>
    </link>
    </xacro:if>
  </xacro:macro>

  <link name="base">
    <xacro:box_inertial sx="$(arg body_x)" sy="$(arg body_y)" sz="$(arg body_z)" density="$(arg body_density)"/>
    <visual>
      <geometry><box size="$(arg body_x) $(arg body_y) $(arg body_z)"/></geometry>
    </visual>
    <collision>
      <geometry><box size="$(arg body_x) $(arg body_y) $(arg body_z)"/></geometry>
    </collision>
  </link>

  <xacro:leg i="0"/>
  <xacro:leg i="1"/>
  <xacro:leg i="2"/>
  <xacro:leg i="3"/>
  <xacro:leg i="4"/>
  <xacro:leg i="5"/>
</robot>
