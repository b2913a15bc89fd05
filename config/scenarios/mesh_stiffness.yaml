# Paper section 4, Figs. 14-15: three mesh stiffness cases (Young's modulus 45e9, 21e10 and
# 105e10 Pa). Case 1 shows a larger mesh deformation and a high-frequency radial vibration.
name: mesh_stiffness
description: "paper Figs. 14-15: mesh stiffness cases 1-3"
base: ../gear_rig.yaml
duration: 0.1                      # s simulated per run
labels: {figure: "14-15", study: mesh stiffness}
runs:
  - name: case1_soft
    labels: {case: "1", youngs_modulus: "45e9 Pa"}
    set: {mesh.stiffness_one_pair: 0.55e+8, mesh.stiffness_two_pair: 0.77e+8}
  - name: case2_medium
    labels: {case: "2", youngs_modulus: "21e10 Pa"}
    set: {mesh.stiffness_one_pair: 1.07e+8, mesh.stiffness_two_pair: 1.53e+8}
  - name: case3_stiff
    labels: {case: "3", youngs_modulus: "105e10 Pa"}
    set: {mesh.stiffness_one_pair: 5.05e+8, mesh.stiffness_two_pair: 7.31e+8}
