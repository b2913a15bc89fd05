#!/usr/bin/env bash
# The main job, from a clean clone: the rig in real time on its packaged defaults (the paper's
# Table 1) as a ROS 2 node (rclpy on the ROS 2 Jazzy wheels; the Cyclone DDS side where they
# do not install), recording every topic to recordings/rig-<time>.mcap.
#   bash scripts/rig.sh                   # run until Ctrl-C (the recording is finalized)
#   bash scripts/rig.sh --rerun spawn     # ... and watch it live in Rerun
#   bash scripts/rig.sh --duration 10 --set load.drive_torque=20
#   bash scripts/rig.sh --ros-args -r __ns:=/lab -p load.drive_torque:=20.0
# ROS 2 discovery stays on this host unless ROS_AUTOMATIC_DISCOVERY_RANGE says otherwise
# (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET bash scripts/rig.sh: visible on the local network).
source "$(dirname "${BASH_SOURCE[0]}")/_venv.sh"
cd "$ROOT"
mkdir -p recordings
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
exec gear-rig-sim run --config config/gear_rig.yaml --record "recordings/rig-$(date +%Y%m%d-%H%M%S).mcap" "$@"
