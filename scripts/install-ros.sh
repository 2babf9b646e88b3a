#!/usr/bin/env bash
# Installs the real ROS 1 master and clients that the robot-adapter tests run against, from
# Debian bookworm's own packages (ros_comm 1.15, Noetic-era): rosmaster, rospy, rostopic,
# rosmsg, actionlib (Python) and the message packages the adapter speaks.
#
# Idempotent: when every tool is already present it returns in well under a second without
# touching apt. Needs root (or sudo) otherwise. Exit codes: 0 ok, 1 install failed or a tool is
# still missing afterwards.
set -euo pipefail

PACKAGES=(
  ros-core
  python3-rosmaster python3-rospy python3-rostopic python3-rosmsg python3-rosnode
  python3-actionlib python3-actionlib-msgs
  python3-std-msgs python3-geometry-msgs python3-nav-msgs python3-move-base-msgs python3-tf2-msgs
  python3-map-msgs
  ros-std-msgs ros-geometry-msgs ros-nav-msgs ros-move-base-msgs ros-actionlib-msgs ros-tf2-msgs
  ros-map-msgs
)

have_all() {
  command -v rosmaster >/dev/null 2>&1 &&
    command -v rostopic >/dev/null 2>&1 &&
    command -v rosmsg >/dev/null 2>&1 &&
    /usr/bin/python3 -c 'import rospy, actionlib, move_base_msgs.msg, nav_msgs.msg, geometry_msgs.msg, tf2_msgs.msg, map_msgs.msg' >/dev/null 2>&1
}

if have_all; then
  echo "install-ros: ROS 1 tools already installed ($(command -v rosmaster))"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  SUDO="sudo"
fi

export DEBIAN_FRONTEND=noninteractive
# dpkg may be locked by another apt run on a shared machine: retry a few times.
for attempt in 1 2 3 4 5 6; do
  if $SUDO apt-get update -qq && $SUDO apt-get install -y -qq --no-install-recommends "${PACKAGES[@]}"; then
    break
  fi
  if [ "$attempt" -eq 6 ]; then
    echo "install-ros: apt-get failed" >&2
    exit 1
  fi
  echo "install-ros: apt-get failed (attempt $attempt), retrying in 10 s" >&2
  sleep 10
done

if ! have_all; then
  echo "install-ros: packages installed but a ROS tool or Python module is still missing" >&2
  exit 1
fi
echo "install-ros: installed ROS 1 tools ($(command -v rosmaster))"
