# Eccentricity / run-out (the paper's eps1, eps2 of eq. 1): a 1x shaft-order component whose
# amplitude docs/faults.md derives (gear_rig_sim.model.faults.unbalance_response).
name: eccentricity
description: "eccentric pinion or gear, 25/50/100 um"
base: ../gear_rig.yaml
duration: 0.5
set: {initial.state: steady}
labels: {fault: eccentricity}
runs:
  - {name: pinion_25um, labels: {wheel: pinion, severity: "2.5e-5 m"}, set: {pinion.eccentricity: 2.5e-5}}
  - {name: pinion_50um, labels: {wheel: pinion, severity: "5e-5 m"}, set: {pinion.eccentricity: 5.0e-5}}
  - {name: pinion_100um, labels: {wheel: pinion, severity: "1e-4 m"}, set: {pinion.eccentricity: 1.0e-4}}
  - {name: gear_25um, labels: {wheel: gear, severity: "2.5e-5 m"}, set: {gear.eccentricity: 2.5e-5}}
  - {name: gear_50um, labels: {wheel: gear, severity: "5e-5 m"}, set: {gear.eccentricity: 5.0e-5}}
  - {name: gear_100um, labels: {wheel: gear, severity: "1e-4 m"}, set: {gear.eccentricity: 1.0e-4}}
