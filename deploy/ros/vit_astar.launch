<?xml version="1.0"?>
<!-- The ViT-A* robot adapter on the robot's ROS master, with a robot profile.

       export ROS_PACKAGE_PATH=$PWD/deploy:$ROS_PACKAGE_PATH     # deploy/ros is package vit_astar
       roslaunch deploy/ros/vit_astar.launch robot:=go1 router:=tcp/10.0.0.5:7447
       roslaunch deploy/ros/vit_astar.launch profile:=/etc/vitastar/lab-spot.yaml rviz:=true
       roslaunch deploy/ros/vit_astar.launch robot:=go1 router:=tcp/10.0.0.5:7447 \
           zenoh_config:=/etc/vitastar/credentials/go1.json5       # a secure router

     robot-adapter must be on PATH (or named by VITASTAR_ROBOT_ADAPTER). Goals come on
     /vit_astar/goal (the RViz config's "2D Nav Goal"); the adapter publishes map -> odom on /tf
     unless the profile says `map_odom_tf: false` or extra_args passes the no-map-odom-tf flag. -->
<launch>
  <arg name="robot" default="spot" doc="built-in robot profile: spot or go1"/>
  <arg name="profile" default="" doc="a profile YAML file; when set it replaces the built-in one"/>
  <arg name="router" default="tcp/localhost:7447" doc="Zenoh endpoint the adapter connects to"/>
  <arg name="zenoh_config" default="" doc="the robot's Zenoh client config (its identity: `vitastar credentials` writes credentials/ROBOT_ID.json5); needed by a secure router"/>
  <arg name="extra_args" default="" doc="more robot-adapter flags, e.g. --no-map-odom-tf"/>
  <arg name="rviz" default="false" doc="also start RViz with deploy/rviz/vit_astar.rviz"/>

  <arg name="profile_flag" value="--robot $(arg robot)" if="$(eval profile == '')"/>
  <arg name="profile_flag" value="--profile $(arg profile)" unless="$(eval profile == '')"/>
  <arg name="config_flag" value="" if="$(eval zenoh_config == '')"/>
  <arg name="config_flag" value="--config $(arg zenoh_config)" unless="$(eval zenoh_config == '')"/>

  <node name="vitastar_robot_adapter" pkg="vit_astar" type="robot_adapter" output="screen"
        required="true" args="$(arg profile_flag) $(arg config_flag) --mode client --connect $(arg router) $(arg extra_args)"/>

  <node if="$(arg rviz)" name="rviz" pkg="rviz" type="rviz"
        args="-d $(dirname)/../rviz/vit_astar.rviz"/>
</launch>
