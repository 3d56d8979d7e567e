<?xml version="1.0"?>
<!--
  legdet_node: legs, people and tracks from a sensor_msgs/LaserScan topic (docs/ros.md).
  roslaunch finds the node through package.xml beside this folder: put that folder on
  ROS_PACKAGE_PATH, e.g.
    export ROS_PACKAGE_PATH=$(python -c 'import legdet.ros, os; print(os.path.dirname(legdet.ros.__file__))'):$ROS_PACKAGE_PATH
    roslaunch legdet legdet.launch scan_topic:=/front/scan python:=$(which python)
  An argument left empty keeps legdet's default.
-->
<launch>
  <!-- interpreter that has legdet installed (e.g. a venv's python); empty: python3 on PATH -->
  <arg name="python" default=""/>
  <arg name="node_name" default="legdet_node"/>
  <!-- sensor_msgs/LaserScan input; relative names resolve in the launch namespace -->
  <arg name="scan_topic" default="scan"/>
  <!-- model file; empty: the model shipped with legdet -->
  <arg name="model" default=""/>
  <!-- TOML config file whose [detect] and [track] tables the parameters below override -->
  <arg name="config" default=""/>
  <!-- segments at or above this leg probability are legs; empty: the model's own threshold -->
  <arg name="leg_threshold" default=""/>
  <!-- two legs at most this far apart can be one person (m); empty: config default 0.8 -->
  <arg name="max_leg_pair_distance" default=""/>
  <!-- an unpaired leg is a person at or above this probability; empty: config default -->
  <arg name="single_leg_min_probability" default=""/>
  <!-- a confirmed track is deleted after more consecutive unmatched scans; empty: default -->
  <arg name="max_misses" default=""/>
  <!-- optional nav_msgs/Odometry of the robot for the tracker; empty: robot standing still -->
  <arg name="odom_topic" default=""/>
  <!-- frame the odometry must be given in; empty: any -->
  <arg name="fixed_frame" default="odom"/>
  <!-- laser pose "x y yaw" (m, m, rad) in the odometry's child (robot) frame -->
  <arg name="laser_mount" default="0 0 0"/>
  <!-- a bad-input warning of one kind is logged at most once per this many seconds -->
  <arg name="warning_period" default="10"/>
  <!-- publish and track in this frame (the odometry's fixed_frame); empty: each scan's frame -->
  <arg name="frame" default=""/>
  <!-- detect only at bearings "LOW,HIGH" (degrees) and distances "LOW,HIGH" (m); empty: all -->
  <arg name="fov" default=""/>
  <arg name="range" default=""/>

  <node name="$(arg node_name)" pkg="legdet" type="legdet_node" output="screen"
        launch-prefix="$(arg python)" required="false">
    <param name="scan_topic" type="str" value="$(arg scan_topic)"/>
    <param name="model" type="str" value="$(arg model)"/>
    <param name="config" type="str" value="$(arg config)"/>
    <param name="leg_threshold" type="str" value="$(arg leg_threshold)"/>
    <param name="max_leg_pair_distance" type="str" value="$(arg max_leg_pair_distance)"/>
    <param name="single_leg_min_probability" type="str"
           value="$(arg single_leg_min_probability)"/>
    <param name="max_misses" type="str" value="$(arg max_misses)"/>
    <param name="odom_topic" type="str" value="$(arg odom_topic)"/>
    <param name="fixed_frame" type="str" value="$(arg fixed_frame)"/>
    <param name="laser_mount" type="str" value="$(arg laser_mount)"/>
    <param name="warning_period" type="str" value="$(arg warning_period)"/>
    <param name="frame" type="str" value="$(arg frame)"/>
    <param name="fov" type="str" value="$(arg fov)"/>
    <param name="range" type="str" value="$(arg range)"/>
  </node>
</launch>
