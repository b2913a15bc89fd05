# A bearing stiffness change (a worn or loosened support): the gear's bearing at 75, 60 and
# 50 % of the paper's 1e6 N/m, the pinion's unchanged. (At 45 N m and 40 % the integration
# fails: the mesh force drives the line of action towards d' = R1 + R2.)
name: bearing_fault
description: "soft gear bearing: 75/60/50 % of k_b = 1e6 N/m"
base: ../gear_rig.yaml
duration: 0.5
set: {initial.state: steady}
labels: {fault: bearing, wheel: gear}
runs:
  - {name: kb2_75pct, labels: {severity: "0.25"}, set: {gear.bearing_stiffness: 7.5e+5}}
  - {name: kb2_60pct, labels: {severity: "0.4"}, set: {gear.bearing_stiffness: 6.0e+5}}
  - {name: kb2_50pct, labels: {severity: "0.5"}, set: {gear.bearing_stiffness: 5.0e+5}}
