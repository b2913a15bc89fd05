# Labelled diagnosis dataset (docs/faults.md, docs/datasets.md): healthy, a cracked pinion tooth 3
# at three depths, an eccentric gear and a soft gear bearing, each at four operating points as a
# test rig runs them: the motor holds the pinion at 30 or 45 Hz (drive.mode speed, PI control) and
# the brake on the gear loads it with 5 or 10 N m, so speed and load are set apart (in torque
# mode Table 1's torsional damping would take most of the torque and make the load set the
# speed). Table 1's torsional damping (0.1 N m s to ground) is kept here, the paper's rig, and
# adds 12.6 / 18.8 N m of its own at 30 / 45 Hz to the gear's load: the mean mesh force is
# 630-1070 N. Heavier brakes lower the contact ratio on Table 1's soft bearings towards 1
# (1.09 for the soft gear bearing at 45 Hz and 10 N m). Over config/realistic.yaml (gear-rig-sim
# datasets' realistic difficulty) the torsional damping is bearing friction and the brake
# carries the whole load: mean mesh forces 180-360 N.
# Every run has its own noise seed; the labels (fault type, tooth, severity, speed, load, seed)
# go into each recording's metadata, as the PHM 2009 gearbox data is labelled.
# Run with: gear-rig-sim sweep config/scenarios/diagnosis.yaml --out DIR
name: diagnosis
description: "diagnosis dataset: healthy, crack 25/50/75 %, eccentric gear, soft bearing at 30/45 Hz x 5/10 N m brake"
base: ../gear_rig.yaml
duration: 0.6                      # s per run (18 to 27 pinion revolutions)
set:
  initial.state: steady
  drive.mode: speed
  sensor.noise_density: 0.05       # (m/s^2)/sqrt(Hz)
  sensor.oversampling: 4           # anti-alias FIR at 200 kHz, decimated to 50 kHz
labels: {dataset: gear-diagnosis-v2, sensor: "accelerometer 0.05 (m/s^2)/sqrt(Hz), AA FIR"}
runs:
  - name: healthy_30Hz_low
    labels: {fault: healthy, tooth: "none", severity: "0", speed: "30 Hz", load: "5 N m brake (low)", seed: "101"}
    set: {drive.speed: 188.4956, load.brake_torque: 5.0, sensor.seed: 101}
  - name: crack25_30Hz_low
    labels: {fault: crack, tooth: "pinion 3", severity: "0.25", speed: "30 Hz", load: "5 N m brake (low)", seed: "102"}
    set: {fault.type: "crack", fault.tooth: 3, fault.severity: 0.25, drive.speed: 188.4956, load.brake_torque: 5.0, sensor.seed: 102}
  - name: crack50_30Hz_low
    labels: {fault: crack, tooth: "pinion 3", severity: "0.5", speed: "30 Hz", load: "5 N m brake (low)", seed: "103"}
    set: {fault.type: "crack", fault.tooth: 3, fault.severity: 0.5, drive.speed: 188.4956, load.brake_torque: 5.0, sensor.seed: 103}
  - name: crack75_30Hz_low
    labels: {fault: crack, tooth: "pinion 3", severity: "0.75", speed: "30 Hz", load: "5 N m brake (low)", seed: "104"}
    set: {fault.type: "crack", fault.tooth: 3, fault.severity: 0.75, drive.speed: 188.4956, load.brake_torque: 5.0, sensor.seed: 104}
  - name: eccentric_gear_30Hz_low
    labels: {fault: eccentricity, tooth: "none", severity: "1e-4 m", speed: "30 Hz", load: "5 N m brake (low)", seed: "105"}
    set: {gear.eccentricity: 0.0001, drive.speed: 188.4956, load.brake_torque: 5.0, sensor.seed: 105}
  - name: soft_bearing_30Hz_low
    labels: {fault: bearing, tooth: "none", severity: "0.5", speed: "30 Hz", load: "5 N m brake (low)", seed: "106"}
    set: {gear.bearing_stiffness: 500000.0, drive.speed: 188.4956, load.brake_torque: 5.0, sensor.seed: 106}
  - name: healthy_30Hz_high
    labels: {fault: healthy, tooth: "none", severity: "0", speed: "30 Hz", load: "10 N m brake (high)", seed: "107"}
    set: {drive.speed: 188.4956, load.brake_torque: 10.0, sensor.seed: 107}
  - name: crack25_30Hz_high
    labels: {fault: crack, tooth: "pinion 3", severity: "0.25", speed: "30 Hz", load: "10 N m brake (high)", seed: "108"}
    set: {fault.type: "crack", fault.tooth: 3, fault.severity: 0.25, drive.speed: 188.4956, load.brake_torque: 10.0, sensor.seed: 108}
  - name: crack50_30Hz_high
    labels: {fault: crack, tooth: "pinion 3", severity: "0.5", speed: "30 Hz", load: "10 N m brake (high)", seed: "109"}
    set: {fault.type: "crack", fault.tooth: 3, fault.severity: 0.5, drive.speed: 188.4956, load.brake_torque: 10.0, sensor.seed: 109}
  - name: crack75_30Hz_high
    labels: {fault: crack, tooth: "pinion 3", severity: "0.75", speed: "30 Hz", load: "10 N m brake (high)", seed: "110"}
    set: {fault.type: "crack", fault.tooth: 3, fault.severity: 0.75, drive.speed: 188.4956, load.brake_torque: 10.0, sensor.seed: 110}
  - name: eccentric_gear_30Hz_high
    labels: {fault: eccentricity, tooth: "none", severity: "1e-4 m", speed: "30 Hz", load: "10 N m brake (high)", seed: "111"}
    set: {gear.eccentricity: 0.0001, drive.speed: 188.4956, load.brake_torque: 10.0, sensor.seed: 111}
  - name: soft_bearing_30Hz_high
    labels: {fault: bearing, tooth: "none", severity: "0.5", speed: "30 Hz", load: "10 N m brake (high)", seed: "112"}
    set: {gear.bearing_stiffness: 500000.0, drive.speed: 188.4956, load.brake_torque: 10.0, sensor.seed: 112}
  - name: healthy_45Hz_low
    labels: {fault: healthy, tooth: "none", severity: "0", speed: "45 Hz", load: "5 N m brake (low)", seed: "113"}
    set: {drive.speed: 282.7433, load.brake_torque: 5.0, sensor.seed: 113}
  - name: crack25_45Hz_low
    labels: {fault: crack, tooth: "pinion 3", severity: "0.25", speed: "45 Hz", load: "5 N m brake (low)", seed: "114"}
    set: {fault.type: "crack", fault.tooth: 3, fault.severity: 0.25, drive.speed: 282.7433, load.brake_torque: 5.0, sensor.seed: 114}
  - name: crack50_45Hz_low
    labels: {fault: crack, tooth: "pinion 3", severity: "0.5", speed: "45 Hz", load: "5 N m brake (low)", seed: "115"}
    set: {fault.type: "crack", fault.tooth: 3, fault.severity: 0.5, drive.speed: 282.7433, load.brake_torque: 5.0, sensor.seed: 115}
  - name: crack75_45Hz_low
    labels: {fault: crack, tooth: "pinion 3", severity: "0.75", speed: "45 Hz", load: "5 N m brake (low)", seed: "116"}
    set: {fault.type: "crack", fault.tooth: 3, fault.severity: 0.75, drive.speed: 282.7433, load.brake_torque: 5.0, sensor.seed: 116}
  - name: eccentric_gear_45Hz_low
    labels: {fault: eccentricity, tooth: "none", severity: "1e-4 m", speed: "45 Hz", load: "5 N m brake (low)", seed: "117"}
    set: {gear.eccentricity: 0.0001, drive.speed: 282.7433, load.brake_torque: 5.0, sensor.seed: 117}
  - name: soft_bearing_45Hz_low
    labels: {fault: bearing, tooth: "none", severity: "0.5", speed: "45 Hz", load: "5 N m brake (low)", seed: "118"}
    set: {gear.bearing_stiffness: 500000.0, drive.speed: 282.7433, load.brake_torque: 5.0, sensor.seed: 118}
  - name: healthy_45Hz_high
    labels: {fault: healthy, tooth: "none", severity: "0", speed: "45 Hz", load: "10 N m brake (high)", seed: "119"}
    set: {drive.speed: 282.7433, load.brake_torque: 10.0, sensor.seed: 119}
  - name: crack25_45Hz_high
    labels: {fault: crack, tooth: "pinion 3", severity: "0.25", speed: "45 Hz", load: "10 N m brake (high)", seed: "120"}
    set: {fault.type: "crack", fault.tooth: 3, fault.severity: 0.25, drive.speed: 282.7433, load.brake_torque: 10.0, sensor.seed: 120}
  - name: crack50_45Hz_high
    labels: {fault: crack, tooth: "pinion 3", severity: "0.5", speed: "45 Hz", load: "10 N m brake (high)", seed: "121"}
    set: {fault.type: "crack", fault.tooth: 3, fault.severity: 0.5, drive.speed: 282.7433, load.brake_torque: 10.0, sensor.seed: 121}
  - name: crack75_45Hz_high
    labels: {fault: crack, tooth: "pinion 3", severity: "0.75", speed: "45 Hz", load: "10 N m brake (high)", seed: "122"}
    set: {fault.type: "crack", fault.tooth: 3, fault.severity: 0.75, drive.speed: 282.7433, load.brake_torque: 10.0, sensor.seed: 122}
  - name: eccentric_gear_45Hz_high
    labels: {fault: eccentricity, tooth: "none", severity: "1e-4 m", speed: "45 Hz", load: "10 N m brake (high)", seed: "123"}
    set: {gear.eccentricity: 0.0001, drive.speed: 282.7433, load.brake_torque: 10.0, sensor.seed: 123}
  - name: soft_bearing_45Hz_high
    labels: {fault: bearing, tooth: "none", severity: "0.5", speed: "45 Hz", load: "10 N m brake (high)", seed: "124"}
    set: {gear.bearing_stiffness: 500000.0, drive.speed: 282.7433, load.brake_torque: 10.0, sensor.seed: 124}
