# Paper section 4, Figs. 11-13: bearing stiffness k_b = 1e6, 5e6, 1e7 N/m (pinion and gear).
# Larger radial vibration and pressure-angle / contact-ratio fluctuation as k_b decreases;
# steady state at k_b = 1e6 N/m: pressure angle 18.38 deg, contact ratio 1.67.
name: bearing_stiffness
description: "paper Figs. 11-13: bearing stiffness 1e6, 5e6, 1e7 N/m"
base: ../gear_rig.yaml
duration: 0.1                      # s simulated per run
labels: {figure: "11-13", study: bearing stiffness}
runs:
  - name: kb_1e6
    labels: {bearing_stiffness: "1e6 N/m"}
    set: {pinion.bearing_stiffness: 1.0e+6, gear.bearing_stiffness: 1.0e+6}
  - name: kb_5e6
    labels: {bearing_stiffness: "5e6 N/m"}
    set: {pinion.bearing_stiffness: 5.0e+6, gear.bearing_stiffness: 5.0e+6}
  - name: kb_1e7
    labels: {bearing_stiffness: "1e7 N/m"}
    set: {pinion.bearing_stiffness: 1.0e+7, gear.bearing_stiffness: 1.0e+7}
