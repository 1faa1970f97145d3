<?xml version="1.0"?>
<!--
  Quanser SRV02 rotary servo with the rotary flexible joint module, as parameterised in
  Table 1 of the paper (see urdf/README.md for every element, its unit and its source).
  The arm moves in the horizontal plane: both joint axes are +z, gravity is along -z.
  Standard URDF carries the inertias, the joints and the viscous friction (<dynamics damping>);
  the gear ratio sits in the standard <transmission>; what URDF cannot say (spring stiffness,
  motor constants, voltage limit) is in the namespaced flexarm:* elements at the end, which
  other URDF tools ignore.
-->
<robot name="srv02_rotflex" xmlns:flexarm="urn:flexarm:urdf:1">
  <!-- Fixed world frame: no inertial, so it is the fixed root. -->
  <link name="base"/>

  <!-- Servo output hub: Jeq is its inertia about the motor axis (COM on the axis).
       The geometry of every link is the uniform box with the link's mass and inertia (edges
       a_x = sqrt(6 (Iyy + Izz - Ixx) / m) and cyclic), so that geometry and inertial agree;
       only contact scenarios use it. -->
  <link name="hub">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.0018"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.18973665961010278 0.18973665961010278 0.0632455532033676"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.18973665961010278 0.18973665961010278 0.0632455532033676"/></geometry>
    </collision>
  </link>

  <!-- Flexible link: 64 g, COM 0.149 m out along x (the middle of the 0.298 m arm).
       izz about the COM is chosen so that izz + m r^2 = Jarm = 0.0033 kg m^2 about the pivot:
       0.001879136 + 0.064 * 0.149^2 = 0.001879136 + 0.001420864 = 0.0033. The paper's Jarm is
       larger than a uniform 0.298 m bar of 64 g would have, so the box of that inertia is
       0.594 m long: it reaches 0.446 m out and 0.148 m behind the pivot. -->
  <link name="arm">
    <inertial>
      <origin xyz="0.149 0 0" rpy="0 0 0"/>
      <mass value="0.064"/>
      <inertia ixx="0.000001" ixy="0" ixz="0" iyy="0.001879136" iyz="0" izz="0.001879136"/>
    </inertial>
    <visual>
      <origin xyz="0.149 0 0" rpy="0 0 0"/>
      <geometry><box size="0.5935016849175746 0.009682458365518135 0.009682458365518135"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.149 0 0" rpy="0 0 0"/>
      <geometry><box size="0.5935016849175746 0.009682458365518135 0.009682458365518135"/></geometry>
    </collision>
  </link>

  <!-- Motor joint: theta. damping = Beq (viscous friction of the servo, N m s/rad). -->
  <joint name="motor" type="continuous">
    <parent link="base"/>
    <child link="hub"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="0.015" friction="0"/>
  </joint>

  <!-- Flexible joint: alpha, coaxial with the motor axis. The spring is flexarm:spring below. -->
  <joint name="flex" type="continuous">
    <parent link="hub"/>
    <child link="arm"/>
    <origin xyz="0 0 0.02" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="0" friction="0"/>
  </joint>

  <transmission name="srv02_gearbox">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="srv02_motor">
      <mechanicalReduction>70</mechanicalReduction>
    </actuator>
  </transmission>

  <!-- Torsional spring of the flexible joint: tau = -stiffness (alpha - rest_angle). -->
  <flexarm:spring joint="flex" stiffness="1.3" rest_angle="0"/>

  <!-- DC motor behind the transmission: tau = eta_m eta_g Kt Kg (Vm - Kg Km theta_dot) / Rm. -->
  <flexarm:motor joint="motor" actuator="srv02_motor"
                 torque_constant="0.00767" back_emf_constant="0.0077"
                 armature_resistance="2.6" motor_efficiency="0.69" gearbox_efficiency="0.90"
                 voltage_limit="10"/>
</robot>
