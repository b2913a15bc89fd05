# gear_rig_sim parameter set "realistic": the paper's tooth pair (Table 1's teeth, radii,
# centre distance and mesh stiffness) built into a laboratory rig as one would build it, so
# that both accelerometers read what measured rigs read (docs/datasets.md "The realistic rig"
# has the arithmetic). Every key not listed keeps its Table 1 / section 4 value
# (config/gear_rig.yaml). Use: gear-rig-sim simulate --config config/realistic.yaml ...
# or ros2 run ... --ros-args --params-file config/realistic.yaml.
#
# 1. The wheels on their shafts. Table 1's masses are the bare wheels (I1 = 1.39e-5 kg m^2,
#    a 40 mm disc of 10 mm), which put 1000-1700 g on a sensor 7 cm out. Here each wheel sits
#    on a steel shaft of 30 mm between two 6206 ball bearings 80 mm apart (m = rho pi r^2 L =
#    0.444 kg, I = m r^2 / 2 = 4.99e-5 kg m^2; rho = 7850 kg/m^3), and the pinion shaft carries
#    the disc on which the rotating accelerometer sits 70 mm out: steel, 150 mm x 8 mm,
#    1.110 kg, 3.121e-3 kg m^2. The motor and the brake hang on flexible couplings (torsional
#    modes of tens of Hz), which isolate them from the mesh at kHz: their inertia is not added.
# 2. Supports: a 30 mm ball bearing under a few hundred newtons is about 1e8 N/m radially
#    (the load-deflection relation of Harris & Kotzalas, Rolling Bearing Analysis, 5th ed., 2007; rolling bearings are
#    1e8-1e9 N/m), two per shaft in parallel, in series with the shaft's bending at the wheel
#    (48 E I / L^3 = 7.8e8 N/m): 1.6e8 N/m. Radial damping 2 % of critical for each wheel on its
#    support, c = 2 (0.02) sqrt(k m) (bolted steel and ball bearings: 1-5 %).
# 3. Torsional damping to ground is bearing friction only: M = mu P d / 2 (SKF's simplified
#    friction model, mu = 0.0015 for deep-groove ball bearings) gives 0.012 N m per shaft at the
#    mean bearing loads, 5e-5 N m s at 40 Hz. Table 1's 0.1 N m s (31 N m of the 45 N m to
#    ground at 311 rad/s) is not a rig's: here the brake takes the power.
# 4. Operating point like a rig's: the motor holds the pinion at 40 Hz (drive.mode speed; PI
#    gains K_p = J_eq x 126 rad/s, the PI zero at a quarter of that), the brake on the gear
#    loads it with 15 N m (10 N m on the pinion, a mean mesh force of 532 N).
# 5. The mesh mode's damping ratio is 5.0 %, every contribution counted (gear_rig_sim.model.modes:
#    mesh, bearings, torsional friction, the speed controller; 5.06 kHz at the default
#    operating point): c_m = 336.1 N s/m (mesh_damping_for). Gear dynamics uses zeta =
#    0.03-0.17: Kasuba & Evans 1981 (ASME J. Mech. Des. 103, 398-409) 0.1-0.2, Kahraman &
#    Singh 1990 (J. Sound Vib. 142, 49-75) 0.01-0.1, Parker, Vijayakar & Imajo 2000 (J. Sound
#    Vib. 237, 435-455) about 0.05. test_modes.py measures it by free decay.
# 6. The housing: the pinion bearing's pillow block as a mode of 1.0 kg modal mass at 3 kHz,
#    5 % damping (a cast housing for a 30 mm shaft weighs 1-1.5 kg).
# 7. Contact loss: teeth carry compression only and the back flanks meet beyond a backlash of
#    0.1 mm on the line of action (module 2 mm; ISO 1328 / AGMA 2002 backlash for this size
#    is 0.05-0.2 mm).
# 8. The accelerometer chain: the interval-mean signal (always), a 4x oversampled anti-alias
#    FIR (docs/faults.md: the accelerations then lag the motion by 14 output samples, 0.28 ms),
#    and white noise of 1e-3 (m/s^2)/sqrt(Hz): the floor of an IEPE accelerometer (100 mV/g,
#    broadband resolution about 3e-4 g rms over 1 Hz-10 kHz) on a 24-bit acquisition card is
#    about 3e-5; a test bench's other vibration sources are larger, 1e-3 is a modest choice.
# 9. Background: broadband at 20 dB below the gear signal of each accelerometer channel (the
#    other machine elements, the structure and the electrical pick-up of a bench, lumped;
#    docs/faults.md "Background"), five harmonics of another machine on the bench at 24.5 Hz
#    (a 4-pole motor at 1470 rev/min) at 5 % of it, and a 0.2 % RMS wander of the drive's speed
#    below 2 Hz (an inverter-fed motor under its speed loop; "Speed fluctuation of the drive").
gear_rig:
  ros__parameters:
    pinion:
      mass: 1.632                  # kg: wheel 0.0784 + shaft 0.444 + sensor disc 1.110
      inertia: 3.185e-3            # kg m^2: 1.39e-5 + 4.99e-5 + 3.121e-3
      bearing_stiffness: 1.6e8     # N/m: 2 bearings of 1e8 in parallel, in series with the shaft's 7.8e8
      radial_damping: 646.0        # N s/m: 2 % of critical, 2 (0.02) sqrt(1.6e8 x 1.632)
      torsional_damping: 5.0e-5    # N m s: ball-bearing friction, 0.012 N m at 40 Hz
    gear:
      mass: 0.6204                 # kg: wheel 0.1765 + shaft 0.444
      inertia: 1.200e-4            # kg m^2: 7.01e-5 + 4.99e-5
      bearing_stiffness: 1.6e8     # N/m
      radial_damping: 398.5        # N s/m: 2 % of critical
      torsional_damping: 5.0e-5    # N m s
    housing:
      mass: 1.0                    # kg, modal mass of the pinion bearing's housing
    mesh:
      damping: 336.1               # N s/m: the mesh mode's total damping ratio 5.0 %
    drive:
      mode: speed                  # the motor holds the pinion speed, the brake loads the gear
      speed: 251.327               # rad/s, 40 Hz
      speed_kp: 0.408              # N m s/rad: J_eq x 126 rad/s, J_eq = I1 + I2 (R1/R2)^2 = 3.238e-3 kg m^2
      speed_ki: 12.85              # N m/rad: K_p x 31.5 rad/s
    load:
      brake_torque: 15.0           # N m on the gear
    backlash:
      enabled: true
      width: 1.0e-4                # m, along the line of action
    sensor:
      noise_density: 1.0e-3        # (m/s^2)/sqrt(Hz)
      oversampling: 4              # anti-alias FIR, cut-off 0.4 f_s
    background:
      enabled: true
      snr_db: 20.0                 # dB, gear signal RMS over broadband background RMS
      shaft_frequency: 24.5        # Hz, another machine on the bench
      shaft_harmonics: 5
      shaft_level: 0.05            # RMS of its harmonics over the gear signal RMS
      speed_fluctuation: 0.002     # RMS of the drive's relative speed wander
      fluctuation_bandwidth: 2.0   # Hz
