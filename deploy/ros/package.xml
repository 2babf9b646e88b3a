<?xml version="1.0"?>
<!-- deploy/ros as the ROS 1 package `vit_astar`, so that roslaunch can start robot-adapter
     (put deploy/ on ROS_PACKAGE_PATH). Nothing is built here: the adapter is a Rust binary. -->
<package format="2">
  <name>vit_astar</name>
  <version>0.1.0</version>
  <description>Launch files and RViz configuration of the ViT-A* robot adapter.</description>
  <maintainer email="vitastar@localhost">ViT-A*</maintainer>
  <license>MIT</license>
  <buildtool_depend>catkin</buildtool_depend>
  <exec_depend>rviz</exec_depend>
</package>
