#!/usr/bin/env bash
# The main job, from a clean clone: the rig in real time on its packaged defaults (the paper's
# Table 1), on ROS 2 topics through the Cyclone DDS side (--backend rclpy on a ROS 2 machine),
# recording every topic to recordings/rig-<time>.mcap.
#   bash scripts/rig.sh                   # run until Ctrl-C (the recording is finalized)
#   bash scripts/rig.sh --rerun spawn     # ... and watch it live in Rerun
#   bash scripts/rig.sh --duration 10 --set load.drive_torque=20
source "$(dirname "${BASH_SOURCE[0]}")/_venv.sh"
cd "$ROOT"
mkdir -p recordings
exec gear-rig-sim run --backend dds --config config/gear_rig.yaml --record "recordings/rig-$(date +%Y%m%d-%H%M%S).mcap" "$@"
