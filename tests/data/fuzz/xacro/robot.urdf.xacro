<?xml version="1.0"?>
<!-- A xacro robot for the parser property tests: args, properties, blocks, arithmetic, an
     include of a sibling file, if/unless. -->
<robot name="xbot" xmlns:xacro="http://ros.org/wiki/xacro">
  <xacro:arg name="with_lidar" default="true"/>
  <xacro:property name="radius" value="0.18"/>
  <xacro:property name="wheel_r" value="${0.07 / 2}"/>
  <xacro:property name="track" value="${2 * (radius - 0.04)}"/>
  <xacro:property name="base_origin">
    <origin xyz="0 0 ${wheel_r + 0.045}" rpy="0 0 0"/>
  </xacro:property>
  <xacro:include filename="$(find xbot_description)/urdf/parts.xacro"/>

  <link name="base_footprint"/>
  <joint name="base_footprint_joint" type="fixed">
    <parent link="base_footprint"/>
    <child link="base_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="base_link">
    <collision>
      <xacro:insert_block name="base_origin"/>
      <geometry><cylinder radius="${radius}" length="0.12"/></geometry>
    </collision>
  </link>
  <link name="wheel_left_link">
    <collision><geometry><cylinder radius="${wheel_r}" length="0.02"/></geometry></collision>
  </link>
  <joint name="wheel_left_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_left_link"/>
    <origin xyz="0 ${track / 2} ${wheel_r}" rpy="${-pi / 2} 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="2.0" velocity="${max_speed / wheel_r}"/>
  </joint>
  <link name="wheel_right_link">
    <collision><geometry><cylinder radius="${wheel_r}" length="0.02"/></geometry></collision>
  </link>
  <joint name="wheel_right_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_right_link"/>
    <origin xyz="0 ${-track / 2} ${wheel_r}" rpy="${-pi / 2} 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="2.0" velocity="${max_speed / wheel_r}"/>
  </joint>
  <xacro:if value="$(arg with_lidar)">
    <link name="base_scan">
      <collision><geometry><cylinder radius="0.035" length="0.04"/></geometry></collision>
    </link>
    <joint name="scan_joint" type="fixed">
      <parent link="base_link"/>
      <child link="base_scan"/>
      <origin xyz="-0.03 0 ${scan_height}" rpy="0 0 0"/>
    </joint>
    <gazebo reference="base_scan">
      <sensor type="ray" name="lidar">
        <update_rate>${scan_hz}</update_rate>
        <ray>
          <scan><horizontal><samples>360</samples><min_angle>0.0</min_angle><max_angle>${2 * pi}</max_angle></horizontal></scan>
          <range><min>0.12</min><max>12.0</max><resolution>0.015</resolution></range>
        </ray>
      </sensor>
    </gazebo>
  </xacro:if>
  <xacro:unless value="$(arg with_lidar)">
    <link name="bumper"/>
  </xacro:unless>
  <gazebo>
    <plugin name="diff_drive" filename="libgazebo_ros_diff_drive.so">
      <left_joint>wheel_left_joint</left_joint>
      <right_joint>wheel_right_joint</right_joint>
      <wheel_separation>${track}</wheel_separation>
      <wheel_diameter>${2 * wheel_r}</wheel_diameter>
      <max_wheel_acceleration>1.0</max_wheel_acceleration>
    </plugin>
  </gazebo>
</robot>
