# Quanser QArm, 4 DOF roll-pitch-pitch-roll (Q1 base yaw, Q2 shoulder, Q3 elbow, Q4 wrist).
# Sources: QArm user manual V2.1 (kinematics, limits), "Frame Assignments" (standard DH),
# "Dynamic Parameters" (masses, centres of mass, inertias), Quanser's Simulink dynamics model
# (friction, reflected rotor inertia). Angles are the encoder angles phi (0 at the home pose);
# the DH angle is theta = phi + theta_offset, theta_offset = -[0, pi/2 - beta, beta, 0] with
# beta = atan(L3 / L2) = atan(0.05 / 0.35) = 0.141897054604164 rad.
# Units are in the key names. Centres of mass and inertias (about the centre of mass) are
# expressed in each link's DH tip frame i.
name: qarm
gravity_m_s2: [0.0, 0.0, -9.80665]   # base frame z0 points up
payload_max_kg: 0.35                 # continuous rating, a point mass at the end of lambda3

joints:
  - name: Q1 base
    dh: {a_m: 0.0, alpha_rad: -1.5707963267948966, d_m: 0.14, theta_offset_rad: 0.0}   # d = lambda1 = L1
    link: {mass_kg: 0.7906, com_m: [0.0, 0.0399, 0.0003], inertia_kg_m2: [1.556e-3, 1.489e-3, 9.624e-4]}
    limits:
      position_min_rad: -2.9670597283903604   # -170 deg
      position_max_rad: 2.9670597283903604    # +170 deg
      velocity_max_rad_s: 1.5707963267948966  # pi/2, servo profile limit
      torque_instantaneous_nm: 10.6           # not to be held longer than 0.1 s
      torque_continuous_nm: 2.65
    friction: {viscous_nm_s_per_rad: 0.2119, coulomb_nm: 0.0838}
    actuator:
      torque_per_current_nm_per_a: 2.409       # 10.6 N m / 4.4 A, one XM540-W270-R
      reflected_rotor_inertia_kg_m2: 0.28
      encoder_counts_per_rev: 4096
      armature_resistance_ohm: 2.727          # PWM drive's motor model, through the gear:
      back_emf_v_s_per_rad: 3.820             # 12 V / 4.4 A stall; 12 V / 30 rev/min no-load (XM540-W270-R at 12 V)
      thermal_time_constant_s: 30            # the motor heat model (docs/hardware.md): no thermal data is
      cooling_time_constant_s: 600           # public for these servos; a winding's fast heating, a housing's slow cooling

  - name: Q2 shoulder
    dh: {a_m: 0.35355339059327373, alpha_rad: 0.0, d_m: 0.0, theta_offset_rad: -1.4288992721907325}  # a = lambda2 = sqrt(L2^2 + L3^2)
    link: {mass_kg: 0.4591, com_m: [-0.1071, -0.0154, -0.0001], inertia_kg_m2: [1.922e-4, 9.541e-3, 9.610e-3]}
    limits:
      position_min_rad: -1.4835298641951802   # -85 deg
      position_max_rad: 1.4835298641951802    # +85 deg
      velocity_max_rad_s: 1.5707963267948966
      torque_instantaneous_nm: 21.2
      torque_continuous_nm: 5.3
    friction: {viscous_nm_s_per_rad: 0.0457, coulomb_nm: 0.6701}
    actuator:
      torque_per_current_nm_per_a: 2.409       # 21.2 N m / 8.8 A, two XM540-W270-R (user manual);
                                               # Quanser's Simulink model uses 1.5 x 2.409 = 3.61
      reflected_rotor_inertia_kg_m2: 0.56
      encoder_counts_per_rev: 4096
      armature_resistance_ohm: 1.364          # PWM drive's motor model, through the gear:
      back_emf_v_s_per_rad: 3.820             # two XM540-W270-R as one: 12 V / 8.8 A; the same no-load speed
      thermal_time_constant_s: 30
      cooling_time_constant_s: 600

  - name: Q3 elbow
    dh: {a_m: 0.0, alpha_rad: -1.5707963267948966, d_m: 0.0, theta_offset_rad: -0.14189705460416394}
    link: {mass_kg: 0.269, com_m: [0.0094, 0.0020, 0.1561], inertia_kg_m2: [2.069e-3, 1.976e-3, 2.679e-4]}
    limits:
      position_min_rad: -1.6580627893946132   # -95 deg
      position_max_rad: 1.3089969389957472    # +75 deg
      velocity_max_rad_s: 1.5707963267948966
      torque_instantaneous_nm: 10.6
      torque_continuous_nm: 2.65
    friction: {viscous_nm_s_per_rad: 0.001, coulomb_nm: 0.6156}
    actuator:
      torque_per_current_nm_per_a: 2.409       # 10.6 N m / 4.4 A, one XM540-W270-R
      reflected_rotor_inertia_kg_m2: 0.14
      encoder_counts_per_rev: 4096
      armature_resistance_ohm: 2.727          # PWM drive's motor model, through the gear:
      back_emf_v_s_per_rad: 3.820             # 12 V / 4.4 A; 12 V / 30 rev/min
      thermal_time_constant_s: 30
      cooling_time_constant_s: 600

  - name: Q4 wrist
    dh: {a_m: 0.0, alpha_rad: 0.0, d_m: 0.40, theta_offset_rad: 0.0}   # d = lambda3 = L4 + L5
    link: {mass_kg: 0.257, com_m: [-0.0116, 0.0, -0.0998], inertia_kg_m2: [1.120e-3, 9.994e-4, 6.528e-4]}
    limits:
      position_min_rad: -2.792526803190927    # -160 deg
      position_max_rad: 2.792526803190927     # +160 deg
      velocity_max_rad_s: 1.5707963267948966
      torque_instantaneous_nm: 4.1
      torque_continuous_nm: 1.0
    friction: {viscous_nm_s_per_rad: 0.008, coulomb_nm: 0.0275}
    actuator:
      torque_per_current_nm_per_a: 1.783       # 4.1 N m / 2.3 A, XM430-W350-R
      reflected_rotor_inertia_kg_m2: 0.0       # not published for the wrist
      encoder_counts_per_rev: 4096
      armature_resistance_ohm: 5.217          # PWM drive's motor model, through the gear:
      back_emf_v_s_per_rad: 2.491             # 12 V / 2.3 A stall; 12 V / 46 rev/min no-load (XM430-W350-R at 12 V)
      thermal_time_constant_s: 30
      cooling_time_constant_s: 600
