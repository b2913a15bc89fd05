# Drive-torque profiles (gear_rig_sim.model.profiles): run-up ramps and load steps.
name: torque_profiles
description: "torque ramps 10 -> 45 N m and steps 20 -> 45 N m, healthy and cracked pinion"
base: ../gear_rig.yaml
duration: 0.4
set: {initial.state: steady, load.drive_torque: 10.0}
runs:
  - name: ramp_healthy
    labels: {fault: healthy, profile: "ramp 10-45 N m over 0.2 s"}
    set: {profile.type: ramp, profile.start: 0.1, profile.duration: 0.2, profile.torque: 45.0}
  - name: ramp_crack50
    labels: {fault: crack, tooth: "pinion 3", severity: "0.5", profile: "ramp 10-45 N m over 0.2 s"}
    set: {profile.type: ramp, profile.start: 0.1, profile.duration: 0.2, profile.torque: 45.0,
          fault.type: crack, fault.tooth: 3, fault.severity: 0.5}
  - name: step_healthy
    labels: {fault: healthy, profile: "step 20-45 N m at 0.2 s"}
    set: {load.drive_torque: 20.0, profile.type: step, profile.start: 0.2, profile.torque: 45.0}
