<?xml version="1.0"?>
<!-- Lets roslaunch find legdet_node (legdet itself is a pip-installed Python package). -->
<package format="2">
  <name>legdet</name>
  <version>0.1.0</version>
  <description>legdet_node: legs, people and tracks from 2D laser scans.</description>
  <maintainer email="maintainers@legdet.invalid">legdet maintainers</maintainer>
  <license>BSD-3-Clause</license>
  <exec_depend>rospy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
</package>
