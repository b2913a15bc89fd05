# Paper section 4, Fig. 10: the four damping cases (radial displacement of the pinion).
# Case 1 all damping; case 2 no radial bearing damping; case 3 no mesh damping;
# case 4 no torsional bearing damping (the pinion speed then grows without bound).
name: damping
description: "paper Fig. 10: damping cases 1-4"
base: ../gear_rig.yaml
duration: 0.1                      # s simulated per run
labels: {figure: "10", study: damping}
runs:
  - name: case1_all
    labels: {case: "1", damping: "c1=5.6, c2=8.4, cm=1.8 N s/m; ct1=ct2=0.1 N m s"}
    set: {pinion.radial_damping: 5.6, gear.radial_damping: 8.4, mesh.damping: 1.8,
          pinion.torsional_damping: 0.1, gear.torsional_damping: 0.1}
  - name: case2_no_radial
    labels: {case: "2", damping: "c1=c2=0, cm=1.8 N s/m; ct1=ct2=0.1 N m s"}
    set: {pinion.radial_damping: 0.0, gear.radial_damping: 0.0, mesh.damping: 1.8,
          pinion.torsional_damping: 0.1, gear.torsional_damping: 0.1}
  - name: case3_no_mesh
    labels: {case: "3", damping: "c1=5.6, c2=8.4, cm=0 N s/m; ct1=ct2=0.1 N m s"}
    set: {pinion.radial_damping: 5.6, gear.radial_damping: 8.4, mesh.damping: 0.0,
          pinion.torsional_damping: 0.1, gear.torsional_damping: 0.1}
  - name: case4_no_torsional
    labels: {case: "4", damping: "c1=5.6, c2=8.4, cm=1.8 N s/m; ct1=ct2=0"}
    set: {pinion.radial_damping: 5.6, gear.radial_damping: 8.4, mesh.damping: 1.8,
          pinion.torsional_damping: 0.0, gear.torsional_damping: 0.0}
