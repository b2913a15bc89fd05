# Labelled diagnosis dataset (issue 7, docs/faults.md): healthy, cracked pinion tooth 3 at
# three depths, eccentric gear, soft gear bearing, each at three loads. Every run has its own
# noise seed; the labels (fault type, tooth, severity, load, seed) go into each recording's
# metadata. Run with: gear-rig-sim sweep config/scenarios/diagnosis.yaml --out DIR
name: diagnosis
description: "diagnosis dataset: healthy, crack 25/50/75 %, eccentric gear, soft bearing at 15/30/45 N m"
base: ../gear_rig.yaml
duration: 0.5                      # s per run (8 to 25 pinion revolutions at 15 to 45 N m)
set:
  initial.state: steady
  sensor.noise_density: 0.05       # (m/s^2)/sqrt(Hz)
  sensor.oversampling: 4           # anti-alias FIR at 200 kHz, decimated to 50 kHz
labels: {dataset: gear-diagnosis-v1, sensor: "accelerometer 0.05 (m/s^2)/sqrt(Hz), AA FIR"}
runs:
  - name: healthy_15Nm
    labels: {fault: healthy, tooth: none, severity: "0", load: "15 N m", seed: "101"}
    set: {load.drive_torque: 15.0, sensor.seed: 101}
  - name: crack25_15Nm
    labels: {fault: crack, tooth: "pinion 3", severity: "0.25", load: "15 N m", seed: "102"}
    set: {fault.type: crack, fault.tooth: 3, fault.severity: 0.25, load.drive_torque: 15.0, sensor.seed: 102}
  - name: crack50_15Nm
    labels: {fault: crack, tooth: "pinion 3", severity: "0.5", load: "15 N m", seed: "103"}
    set: {fault.type: crack, fault.tooth: 3, fault.severity: 0.5, load.drive_torque: 15.0, sensor.seed: 103}
  - name: crack75_15Nm
    labels: {fault: crack, tooth: "pinion 3", severity: "0.75", load: "15 N m", seed: "104"}
    set: {fault.type: crack, fault.tooth: 3, fault.severity: 0.75, load.drive_torque: 15.0, sensor.seed: 104}
  - name: eccentric_gear_15Nm
    labels: {fault: eccentricity, tooth: none, severity: "1e-4 m", load: "15 N m", seed: "105"}
    set: {gear.eccentricity: 0.0001, load.drive_torque: 15.0, sensor.seed: 105}
  - name: soft_bearing_15Nm
    labels: {fault: bearing, tooth: none, severity: "0.5", load: "15 N m", seed: "106"}
    set: {gear.bearing_stiffness: 500000.0, load.drive_torque: 15.0, sensor.seed: 106}
  - name: healthy_30Nm
    labels: {fault: healthy, tooth: none, severity: "0", load: "30 N m", seed: "107"}
    set: {load.drive_torque: 30.0, sensor.seed: 107}
  - name: crack25_30Nm
    labels: {fault: crack, tooth: "pinion 3", severity: "0.25", load: "30 N m", seed: "108"}
    set: {fault.type: crack, fault.tooth: 3, fault.severity: 0.25, load.drive_torque: 30.0, sensor.seed: 108}
  - name: crack50_30Nm
    labels: {fault: crack, tooth: "pinion 3", severity: "0.5", load: "30 N m", seed: "109"}
    set: {fault.type: crack, fault.tooth: 3, fault.severity: 0.5, load.drive_torque: 30.0, sensor.seed: 109}
  - name: crack75_30Nm
    labels: {fault: crack, tooth: "pinion 3", severity: "0.75", load: "30 N m", seed: "110"}
    set: {fault.type: crack, fault.tooth: 3, fault.severity: 0.75, load.drive_torque: 30.0, sensor.seed: 110}
  - name: eccentric_gear_30Nm
    labels: {fault: eccentricity, tooth: none, severity: "1e-4 m", load: "30 N m", seed: "111"}
    set: {gear.eccentricity: 0.0001, load.drive_torque: 30.0, sensor.seed: 111}
  - name: soft_bearing_30Nm
    labels: {fault: bearing, tooth: none, severity: "0.5", load: "30 N m", seed: "112"}
    set: {gear.bearing_stiffness: 500000.0, load.drive_torque: 30.0, sensor.seed: 112}
  - name: healthy_45Nm
    labels: {fault: healthy, tooth: none, severity: "0", load: "45 N m", seed: "113"}
    set: {load.drive_torque: 45.0, sensor.seed: 113}
  - name: crack25_45Nm
    labels: {fault: crack, tooth: "pinion 3", severity: "0.25", load: "45 N m", seed: "114"}
    set: {fault.type: crack, fault.tooth: 3, fault.severity: 0.25, load.drive_torque: 45.0, sensor.seed: 114}
  - name: crack50_45Nm
    labels: {fault: crack, tooth: "pinion 3", severity: "0.5", load: "45 N m", seed: "115"}
    set: {fault.type: crack, fault.tooth: 3, fault.severity: 0.5, load.drive_torque: 45.0, sensor.seed: 115}
  - name: crack75_45Nm
    labels: {fault: crack, tooth: "pinion 3", severity: "0.75", load: "45 N m", seed: "116"}
    set: {fault.type: crack, fault.tooth: 3, fault.severity: 0.75, load.drive_torque: 45.0, sensor.seed: 116}
  - name: eccentric_gear_45Nm
    labels: {fault: eccentricity, tooth: none, severity: "1e-4 m", load: "45 N m", seed: "117"}
    set: {gear.eccentricity: 0.0001, load.drive_torque: 45.0, sensor.seed: 117}
  - name: soft_bearing_45Nm
    labels: {fault: bearing, tooth: none, severity: "0.5", load: "45 N m", seed: "118"}
    set: {gear.bearing_stiffness: 500000.0, load.drive_torque: 45.0, sensor.seed: 118}
