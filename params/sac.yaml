# Simple adaptive control (SAC) of each joint subsystem of both arms: the paper's Section 4
# (eqs. 16, 18, 19 and the integrator D(s)) with the values of Section 5 b, c. Read by
# pneumarm_sac (nodes/sac_controller); the derivation is in nodes/sac_controller/DERIVATION.md.
#
# Units. Angles in rad. The SAC's own signals (u_SAC = K z, the integral of D(s), H's output)
# are pressure commands in kgf/cm^2 (1 kgf/cm^2 = 98066.5 Pa), the paper's unit: only so do
# its gains make sense (K(0) = -8 on a 0.1 rad error asks for 0.8 kgf/cm^2 = 78 kPa, about
# 20 N*m on the shoulder cylinder). The core outputs dPc per twin cylinder in Pa. With
# z = [e (rad), x_r (rad), u_r (rad/s)] and u = K z:
#   initial_gain_kgf_per_cm2_per_rad     K(0) = K_I(0), M x 3M row-major (per rad/s on u_r)
#   gamma_p_kgf_per_cm2_per_rad3         diag Gamma_P over z (x s^2 on the u_r entries)
#   gamma_i_kgf_per_cm2_per_rad3_s       diag Gamma_I over z (x s^2 on the u_r entries)
#   integrator_gain_kgf_per_cm2_per_rad_s  i of D(s) = diag(i1/s, i2/s)
#   sigma_per_s                          sigma of dK_I/dt = -e z^T Gamma_I - sigma K_I
#
# Channel order of a 2-DOF actuator (s2..s4): the paper's, [roll, bend], with the roll angle's
# sign flipped: channel 1 = -theta_r, channel 2 = theta_b; the compensated command u_p is
# [dPc2, dPc1]. Under that map the paper's H(s) makes CB of the compensated plant diagonal and
# positive (Condition 3); in our own order [theta_b, theta_r], [dPc1, dPc2] it would be
# indefinite. So every two-entry vector below is [roll, bend], copied as printed (e.g. right
# arm s2: K(0) = diag(-6, -8) is -6 on roll, -8 on bend). The map is fixed in code
# (ChannelMap::paper); the loader rejects an H that fails Conditions 1, 2, 3 or 4(i).
/**:
  ros__parameters:
    # The node's own (sac_controller; `arm` has no default and is given per process, e.g.
    # -p arm:=left): which subsystems this process runs, and its real-time input checks.
    subsystems: [1, 2, 3, 4]
    input_timeout_s: 0.05              # real time: inputs stamped older are stale (joint states: no step; impedance states: held)
    input_wait_warn_s: 3.0             # warn once if an input is missing this long after start
    # Step only while the pressure bridge follows the commands (/pressure_bridge/state
    # ACTIVE, stamped at most bridge_state_timeout_s ago); otherwise command its set points
    # and integrate and adapt nothing (a controller whose commands go nowhere winds up), and
    # take over bumplessly when it follows. Not in a lock-step experiment (--no-clock), whose
    # plant waits for every set point.
    wait_for_bridge: true
    bridge_state_timeout_s: 0.25
    control_period_s: 0.01             # the paper's sampling time
    # |dPc| per twin cylinder: P0 - atmosphere = 3.92e5 Pa (params/plant.yaml), so that
    # P1 = P0 - dPc never goes below the atmosphere (the supply leaves the same margin above).
    delta_p_max_pa: 392000.0
    # H's derivative as a filtered backward difference s/(tau s + 1). Half a period: the
    # filter's pole (200 rad/s) sits above H's lead zero (1/0.01 s = 100 rad/s), so the lead
    # acts up to the loop's crossover, while a one-sample jump of the command is spread over
    # about two samples.
    derivative_filter_time_constant_s: 0.005
    # Joint torque feedforward (not in the paper): the impedance controller sends
    # tau_ff = J^T (F* + load) with each impedance_state, the torque the arm must add to push
    # with F* (the grip) and carry an expected load (the ball's weight, from the task); SAC
    # adds gain * R~^-1 tau_ff (the nominal plant below) to its dPc, outside the adaptive law.
    # Without it the grip and the ball's weight are carried by D(s)'s integral alone, which
    # on this plant takes seconds to build and to unwind: at the release the arms, still
    # holding the squeeze, drift 4-5 cm and drag the ball off its stand (DERIVATION.md 9.4).
    # 0 = the paper's structure, 1 = the nominal R~^-1 in full.
    joint_torque_feedforward_gain: 1.0
    # Coulomb friction compensation (not in the paper): each twin cylinder gets
    # gain * F_s/(A r) * tanh(phi_dot/velocity) of its sprocket's wanted rate phi_dot, and each
    # output joint of a 2-DOF actuator gain * F_o * tanh(theta_dot/velocity) through R~^-1,
    # with F_s, F_o the nominal Coulomb friction below (the seals' catalogue friction), added
    # with the torque feedforward, outside the adaptive law. The wanted rate is
    # theta_m_dot + error_rate * (theta_m - theta): the target's rate plus the rate that
    # removes the joint's error, so that a joint held by its seals' static friction is pushed
    # towards its target before the integral has wound up (the stick-slip of DERIVATION.md
    # 9.8). Per subsystem, gain 0..2; 0.4 on the light wrist, which swings at 0.8 (9.6).
    # error_rate 5 1/s with velocity 0.03 rad/s: full compensation from an error of 6 mrad.
    # Over 20 noise seeds each, with the plant's seals at Coulomb/breakaway 0.01/0.02,
    # 0.02/0.03 (shipped) and 0.03/0.045 MPa, none drops the ball (9.8); error_rate 0 is the
    # target's rate alone.
    friction_compensation:
      gain: {s1: 0.8, s2: 0.8, s3: 0.8, s4: 0.4}
      velocity_rad_per_s: 0.03
      error_rate_per_s: 5.0

    # Reference model, eq. (18), on every channel: dx_r/dt = a_r x_r + b_r u_r, y_r = x_r,
    # u_r = (-a_r theta_m + dtheta_m/dt)/b_r = 2 theta_m + dtheta_m/dt (the paper prints
    # "-2.0 theta + dtheta"; only 2 theta_m + dtheta_m tracks theta_m with A_r = -2).
    reference_model:
      a_r_per_s: -2.0
      b_r: 1.0
      # first_order: u_r linear over the period (exact for a ramp theta_m, y_r = theta_m);
      # zero_order: held (y_r lags theta_m by about half a period times its rate).
      hold: first_order

    # What the sigma-modification pulls K_I towards. zero: the paper's
    # dK_I/dt = -e z^T Gamma_I - sigma K_I; initial_gain: ... - sigma (K_I - K(0)).
    sigma_leak_target: zero

    # H(s) of eq. (16): [[d1 s + k1, d2 s + k2], [d3 s + k3, d4 s + k4]], row-major
    # [k1, k2, k3, k4] and [d1, d2, d3, d4] (s), the same for both arms. K_H is the paper's.
    # D_H (the lead) is ours: 60 ms, the pressure loops' measured small-signal lag (54 ms
    # charging, 74-78 ms venting; nodes/plant/examples/pressure_loop.rs), where the paper
    # has 1 ms on the shoulder and 10 ms elsewhere. With the joints' own damping c that
    # small (seals only), each channel m tau s^3 + (m + c tau) s^2 + (c + d G|K|) s + G|K|
    # is stable only if d exceeds about tau - c/(G|K|) (DERIVATION.md 9.3): with the paper's
    # 10 ms the wrist (s4) starts swinging at the load take-over and 4 of 10 noise seeds drop
    # the ball on the physical plant; with 60 ms none of them do (DERIVATION.md 9.6).
    # --paper-structure restores the paper's D_H.
    compensator:
      s1: {k: [1.0], d_s: [0.06]}
      s2: {k: [-1.0, 1.0, 1.0, 1.0], d_s: [-0.06, 0.06, 0.06, 0.06]}
      s3: {k: [-1.0, 1.0, 1.0, 1.0], d_s: [-0.06, 0.06, 0.06, 0.06]}
      s4: {k: [-1.0, 1.0, 1.0, 1.0], d_s: [-0.06, 0.06, 0.06, 0.06]}

    # Nominal plant of each subsystem (eq. 14 without w), our joint order [theta_b, theta_r],
    # both arms alike (mirror images). Used to check the SAC conditions at load and, through
    # the torque per Pa, by the torque feedforward; the adaptive law itself does not use it. Values from the shipped URDF and params/plant.yaml (a test
    # recomputes them):
    #   inertia    M~ = m_ll(theta_0) + 2 I_s (I_s once at the shoulder, one sprocket),
    #              m_ll the diagonal of the arm's M(theta) at the plant's initial pose,
    #              I_s = I_t + m_r r^2. Off the initial pose the diagonal varies widely
    #              (m_11 from 0.02 to 4.6 kg m^2); Condition 3 holds for every positive M~.
    #   viscous    V = c1 + c2 + c_out (c_out = 0 at the shoulder), c = 2 c_seal r^2 per sprocket
    #   torque     A r = 2 A1 r: sprocket torque per Pa of dPc (A1 = 2 A_cap - A_rod)
    #   coulomb    the Coulomb friction at each sprocket and at each output joint, as
    #              identified on the arm (here params/plant.yaml's), for the compensation
    nominal_plant:
      s1: {inertia_kg_m2: [2.4468], viscous_nm_s_per_rad: [0.32],
           twin_cylinder_torque_per_pa_nm_per_pa: 2.8903e-4,
           sprocket_coulomb_nm: 3.142, output_coulomb_nm: 0.0}
      s2: {inertia_kg_m2: [2.6067, 0.49964], viscous_nm_s_per_rad: [0.6915, 0.6915],
           twin_cylinder_torque_per_pa_nm_per_pa: 3.7890e-4,
           sprocket_coulomb_nm: 3.990, output_coulomb_nm: 0.5}
      s3: {inertia_kg_m2: [0.48969, 0.015258], viscous_nm_s_per_rad: [0.25, 0.25],
           twin_cylinder_torque_per_pa_nm_per_pa: 7.4770e-5,
           sprocket_coulomb_nm: 0.804, output_coulomb_nm: 0.3}
      s4: {inertia_kg_m2: [0.023356, 0.001716], viscous_nm_s_per_rad: [0.114, 0.114],
           twin_cylinder_torque_per_pa_nm_per_pa: 2.3122e-5,
           sprocket_coulomb_nm: 0.2513, output_coulomb_nm: 0.1}

    # The paper's Section 5 b, per arm and subsystem. Gamma_P = 0.1 I everywhere.
    left:
      s1:
        sigma_per_s: 0.01
        gamma_p_kgf_per_cm2_per_rad3: [0.1, 0.1, 0.1]
        gamma_i_kgf_per_cm2_per_rad3_s: [1500.0, 0.1, 0.1]
        integrator_gain_kgf_per_cm2_per_rad_s: [3.0]
        initial_gain_kgf_per_cm2_per_rad: [-8.0, 0.0, 0.0]
      s2:
        sigma_per_s: 0.1
        gamma_p_kgf_per_cm2_per_rad3: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
        gamma_i_kgf_per_cm2_per_rad3_s: [1500.0, 1500.0, 0.1, 0.1, 0.1, 0.1]
        integrator_gain_kgf_per_cm2_per_rad_s: [5.0, 5.0]
        initial_gain_kgf_per_cm2_per_rad: [-8.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                           0.0, -8.0, 0.0, 0.0, 0.0, 0.0]
      s3:
        sigma_per_s: 0.2
        gamma_p_kgf_per_cm2_per_rad3: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
        gamma_i_kgf_per_cm2_per_rad3_s: [1500.0, 800.0, 0.1, 0.1, 0.1, 0.1]
        integrator_gain_kgf_per_cm2_per_rad_s: [4.0, 4.0]
        initial_gain_kgf_per_cm2_per_rad: [-5.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                           0.0, -7.0, 0.0, 0.0, 0.0, 0.0]
      s4:
        sigma_per_s: 0.2
        gamma_p_kgf_per_cm2_per_rad3: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
        gamma_i_kgf_per_cm2_per_rad3_s: [1000.0, 800.0, 0.1, 0.1, 0.1, 0.1]
        integrator_gain_kgf_per_cm2_per_rad_s: [2.0, 1.0]
        initial_gain_kgf_per_cm2_per_rad: [-3.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                           0.0, -3.0, 0.0, 0.0, 0.0, 0.0]
    right:
      s1:
        sigma_per_s: 0.01
        gamma_p_kgf_per_cm2_per_rad3: [0.1, 0.1, 0.1]
        gamma_i_kgf_per_cm2_per_rad3_s: [1500.0, 0.1, 0.1]
        integrator_gain_kgf_per_cm2_per_rad_s: [3.0]
        initial_gain_kgf_per_cm2_per_rad: [-8.0, 0.0, 0.0]
      s2:
        sigma_per_s: 0.1
        gamma_p_kgf_per_cm2_per_rad3: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
        gamma_i_kgf_per_cm2_per_rad3_s: [1000.0, 1000.0, 0.1, 0.1, 0.1, 0.1]
        integrator_gain_kgf_per_cm2_per_rad_s: [5.0, 5.0]
        initial_gain_kgf_per_cm2_per_rad: [-6.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                           0.0, -8.0, 0.0, 0.0, 0.0, 0.0]
      s3:
        sigma_per_s: 0.2
        gamma_p_kgf_per_cm2_per_rad3: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
        gamma_i_kgf_per_cm2_per_rad3_s: [500.0, 300.0, 0.1, 0.1, 0.1, 0.1]
        integrator_gain_kgf_per_cm2_per_rad_s: [2.0, 2.0]
        initial_gain_kgf_per_cm2_per_rad: [-6.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                           0.0, -5.0, 0.0, 0.0, 0.0, 0.0]
      s4:
        sigma_per_s: 0.2
        gamma_p_kgf_per_cm2_per_rad3: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
        gamma_i_kgf_per_cm2_per_rad3_s: [300.0, 300.0, 0.1, 0.1, 0.1, 0.1]
        integrator_gain_kgf_per_cm2_per_rad_s: [2.0, 2.0]
        initial_gain_kgf_per_cm2_per_rad: [-5.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                           0.0, -5.0, 0.0, 0.0, 0.0, 0.0]
