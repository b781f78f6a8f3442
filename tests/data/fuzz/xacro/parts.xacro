<?xml version="1.0"?>
<robot xmlns:xacro="http://ros.org/wiki/xacro">
  <xacro:property name="max_speed" value="0.5"/>
  <xacro:property name="scan_height" value="${0.17 + 0.0}"/>
  <xacro:property name="scan_hz" value="10" />
  <xacro:property name="max_speed" default="9.9"/>
</robot>
