# Labelled diagnosis dataset by shaft speed and load (docs/faults.md "Drive and load"): the
# motor holds the pinion at 30, 40 or 50 Hz (speed mode, PI control), the brake on the gear
# loads it with 5, 10 or 15 N m, for a healthy pair, a 50 % root crack on pinion tooth 3 and an
# eccentric gear: 27 runs, each with its own noise seed; speed, load and fault are labels in
# each recording's metadata (as the PHM 2009 gearbox data is labelled). Table 1's torsional
# damping (0.1 N m s) is kept, the paper's rig, and adds 12.6-20.9 N m to the gear's load; a
# 30 N m brake at 50 Hz (1.8 kN of mesh force) took Table 1's soft bearings below a contact
# ratio of 1, so the heaviest brake is 15 N m (m_p 1.18 at 50 Hz).
# Run with: gear-rig-sim sweep config/scenarios/speed_load.yaml --out DIR
name: speed_load
description: "3 speeds (30/40/50 Hz) x 3 brake loads (5/10/15 N m) x healthy, crack 50 %, eccentric gear"
base: ../gear_rig.yaml
duration: 0.5                      # s per run (15 to 25 pinion revolutions)
set:
  initial.state: steady
  drive.mode: speed
  sensor.noise_density: 0.05       # (m/s^2)/sqrt(Hz)
  sensor.oversampling: 4           # anti-alias FIR at 200 kHz, decimated to 50 kHz
labels: {dataset: gear-speed-load-v2, sensor: "accelerometer 0.05 (m/s^2)/sqrt(Hz), AA FIR"}
runs:
  - name: healthy_30Hz_low
    labels: {fault: "healthy", tooth: "none", severity: "0", speed: "30 Hz", load: "5 N m brake (low)", seed: "201"}
    set: {drive.speed: 188.4956, load.brake_torque: 5.0, sensor.seed: 201}
  - name: crack50_30Hz_low
    labels: {fault: "crack", tooth: "pinion 3", severity: "0.5", speed: "30 Hz", load: "5 N m brake (low)", seed: "202"}
    set: {fault.type: "crack", fault.tooth: 3, fault.severity: 0.5, drive.speed: 188.4956, load.brake_torque: 5.0, sensor.seed: 202}
  - name: eccentric_gear_30Hz_low
    labels: {fault: "eccentricity", tooth: "none", severity: "1e-4 m", speed: "30 Hz", load: "5 N m brake (low)", seed: "203"}
    set: {gear.eccentricity: 0.0001, drive.speed: 188.4956, load.brake_torque: 5.0, sensor.seed: 203}
  - name: healthy_30Hz_mid
    labels: {fault: "healthy", tooth: "none", severity: "0", speed: "30 Hz", load: "10 N m brake (mid)", seed: "204"}
    set: {drive.speed: 188.4956, load.brake_torque: 10.0, sensor.seed: 204}
  - name: crack50_30Hz_mid
    labels: {fault: "crack", tooth: "pinion 3", severity: "0.5", speed: "30 Hz", load: "10 N m brake (mid)", seed: "205"}
    set: {fault.type: "crack", fault.tooth: 3, fault.severity: 0.5, drive.speed: 188.4956, load.brake_torque: 10.0, sensor.seed: 205}
  - name: eccentric_gear_30Hz_mid
    labels: {fault: "eccentricity", tooth: "none", severity: "1e-4 m", speed: "30 Hz", load: "10 N m brake (mid)", seed: "206"}
    set: {gear.eccentricity: 0.0001, drive.speed: 188.4956, load.brake_torque: 10.0, sensor.seed: 206}
  - name: healthy_30Hz_high
    labels: {fault: "healthy", tooth: "none", severity: "0", speed: "30 Hz", load: "15 N m brake (high)", seed: "207"}
    set: {drive.speed: 188.4956, load.brake_torque: 15.0, sensor.seed: 207}
  - name: crack50_30Hz_high
    labels: {fault: "crack", tooth: "pinion 3", severity: "0.5", speed: "30 Hz", load: "15 N m brake (high)", seed: "208"}
    set: {fault.type: "crack", fault.tooth: 3, fault.severity: 0.5, drive.speed: 188.4956, load.brake_torque: 15.0, sensor.seed: 208}
  - name: eccentric_gear_30Hz_high
    labels: {fault: "eccentricity", tooth: "none", severity: "1e-4 m", speed: "30 Hz", load: "15 N m brake (high)", seed: "209"}
    set: {gear.eccentricity: 0.0001, drive.speed: 188.4956, load.brake_torque: 15.0, sensor.seed: 209}
  - name: healthy_40Hz_low
    labels: {fault: "healthy", tooth: "none", severity: "0", speed: "40 Hz", load: "5 N m brake (low)", seed: "210"}
    set: {drive.speed: 251.3274, load.brake_torque: 5.0, sensor.seed: 210}
  - name: crack50_40Hz_low
    labels: {fault: "crack", tooth: "pinion 3", severity: "0.5", speed: "40 Hz", load: "5 N m brake (low)", seed: "211"}
    set: {fault.type: "crack", fault.tooth: 3, fault.severity: 0.5, drive.speed: 251.3274, load.brake_torque: 5.0, sensor.seed: 211}
  - name: eccentric_gear_40Hz_low
    labels: {fault: "eccentricity", tooth: "none", severity: "1e-4 m", speed: "40 Hz", load: "5 N m brake (low)", seed: "212"}
    set: {gear.eccentricity: 0.0001, drive.speed: 251.3274, load.brake_torque: 5.0, sensor.seed: 212}
  - name: healthy_40Hz_mid
    labels: {fault: "healthy", tooth: "none", severity: "0", speed: "40 Hz", load: "10 N m brake (mid)", seed: "213"}
    set: {drive.speed: 251.3274, load.brake_torque: 10.0, sensor.seed: 213}
  - name: crack50_40Hz_mid
    labels: {fault: "crack", tooth: "pinion 3", severity: "0.5", speed: "40 Hz", load: "10 N m brake (mid)", seed: "214"}
    set: {fault.type: "crack", fault.tooth: 3, fault.severity: 0.5, drive.speed: 251.3274, load.brake_torque: 10.0, sensor.seed: 214}
  - name: eccentric_gear_40Hz_mid
    labels: {fault: "eccentricity", tooth: "none", severity: "1e-4 m", speed: "40 Hz", load: "10 N m brake (mid)", seed: "215"}
    set: {gear.eccentricity: 0.0001, drive.speed: 251.3274, load.brake_torque: 10.0, sensor.seed: 215}
  - name: healthy_40Hz_high
    labels: {fault: "healthy", tooth: "none", severity: "0", speed: "40 Hz", load: "15 N m brake (high)", seed: "216"}
    set: {drive.speed: 251.3274, load.brake_torque: 15.0, sensor.seed: 216}
  - name: crack50_40Hz_high
    labels: {fault: "crack", tooth: "pinion 3", severity: "0.5", speed: "40 Hz", load: "15 N m brake (high)", seed: "217"}
    set: {fault.type: "crack", fault.tooth: 3, fault.severity: 0.5, drive.speed: 251.3274, load.brake_torque: 15.0, sensor.seed: 217}
  - name: eccentric_gear_40Hz_high
    labels: {fault: "eccentricity", tooth: "none", severity: "1e-4 m", speed: "40 Hz", load: "15 N m brake (high)", seed: "218"}
    set: {gear.eccentricity: 0.0001, drive.speed: 251.3274, load.brake_torque: 15.0, sensor.seed: 218}
  - name: healthy_50Hz_low
    labels: {fault: "healthy", tooth: "none", severity: "0", speed: "50 Hz", load: "5 N m brake (low)", seed: "219"}
    set: {drive.speed: 314.1593, load.brake_torque: 5.0, sensor.seed: 219}
  - name: crack50_50Hz_low
    labels: {fault: "crack", tooth: "pinion 3", severity: "0.5", speed: "50 Hz", load: "5 N m brake (low)", seed: "220"}
    set: {fault.type: "crack", fault.tooth: 3, fault.severity: 0.5, drive.speed: 314.1593, load.brake_torque: 5.0, sensor.seed: 220}
  - name: eccentric_gear_50Hz_low
    labels: {fault: "eccentricity", tooth: "none", severity: "1e-4 m", speed: "50 Hz", load: "5 N m brake (low)", seed: "221"}
    set: {gear.eccentricity: 0.0001, drive.speed: 314.1593, load.brake_torque: 5.0, sensor.seed: 221}
  - name: healthy_50Hz_mid
    labels: {fault: "healthy", tooth: "none", severity: "0", speed: "50 Hz", load: "10 N m brake (mid)", seed: "222"}
    set: {drive.speed: 314.1593, load.brake_torque: 10.0, sensor.seed: 222}
  - name: crack50_50Hz_mid
    labels: {fault: "crack", tooth: "pinion 3", severity: "0.5", speed: "50 Hz", load: "10 N m brake (mid)", seed: "223"}
    set: {fault.type: "crack", fault.tooth: 3, fault.severity: 0.5, drive.speed: 314.1593, load.brake_torque: 10.0, sensor.seed: 223}
  - name: eccentric_gear_50Hz_mid
    labels: {fault: "eccentricity", tooth: "none", severity: "1e-4 m", speed: "50 Hz", load: "10 N m brake (mid)", seed: "224"}
    set: {gear.eccentricity: 0.0001, drive.speed: 314.1593, load.brake_torque: 10.0, sensor.seed: 224}
  - name: healthy_50Hz_high
    labels: {fault: "healthy", tooth: "none", severity: "0", speed: "50 Hz", load: "15 N m brake (high)", seed: "225"}
    set: {drive.speed: 314.1593, load.brake_torque: 15.0, sensor.seed: 225}
  - name: crack50_50Hz_high
    labels: {fault: "crack", tooth: "pinion 3", severity: "0.5", speed: "50 Hz", load: "15 N m brake (high)", seed: "226"}
    set: {fault.type: "crack", fault.tooth: 3, fault.severity: 0.5, drive.speed: 314.1593, load.brake_torque: 15.0, sensor.seed: 226}
  - name: eccentric_gear_50Hz_high
    labels: {fault: "eccentricity", tooth: "none", severity: "1e-4 m", speed: "50 Hz", load: "15 N m brake (high)", seed: "227"}
    set: {gear.eccentricity: 0.0001, drive.speed: 314.1593, load.brake_torque: 15.0, sensor.seed: 227}
