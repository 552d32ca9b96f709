# Position-based impedance control of each hand (eq. 2 of the paper), one section per arm's
# controller node. Axes in the order [x, y, z, rx, ry, rz] of the base frame; orientation as
# the rotation vector of R_m·R_dᵀ.
#
# Units. The paper prints M_m in kg, D_m in N/(mm/s), K_m in N/mm. Read with M_m in kg, the
# y and z axes would be damped 32 times critical; read with M_m in N/(mm/s²) = 1000 kg they
# are critically damped (zeta = 1.00), as the orientation axes are in either reading. We take
# the second reading: every value below is the paper's number times 1000 (kg, N·s/m, N/m).
# Orientation axes: kg·m², N·m·s/rad, N·m/rad, the paper's numbers as printed.
#
# impedance_axis: false is the paper's '*': pure position control on that axis (y_m = y_d).
/left_arm/impedance_controller:
  ros__parameters:
    arm: left
    mass: [100.0, 750.0, 5000.0, 10.0, 10.0, 10.0]            # paper 0.1 0.75 5, x 10^3
    damping: [1500.0, 2130.0, 14200.0, 20.0, 20.0, 20.0]       # paper 1.5 2.13 14.2 N/(mm/s)
    stiffness: [1000.0, 1500.0, 10000.0, 10.0, 10.0, 10.0]     # paper 1.0 1.5 10 N/mm
    impedance_axis: [false, true, true, false, false, false]   # F_l* = [*, -90, 0, *, *, *]
    force_ref: [0.0, -90.0, 0.0, 0.0, 0.0, 0.0]               # N, N·m (unused on '*' axes)
    # The paper writes M_m·ÿ_m; we use M_m·ÿ_e (ÿ_e = ÿ_m − ÿ_d) so that with F = F* the
    # model follows y_d exactly. false restores the printed form.
    acceleration_of_error: true
    # θ_m from θ̇_m = J⁺(θ_m)·(ẏ_m + clik_gain·(y_m − fk(θ_m))): the correction keeps θ_m on y_m.
    clik_gain_per_s: 20.0
    # J⁺ = Q⁻¹Jᵀ(J Q⁻¹Jᵀ + λ²I)⁻¹, Q = diag[2, 1, 1, 0.5, 0.5, 0.5, 0.5] (the paper's);
    # λ² rises from 0 to pinv_max_damping as the smallest singular value of J·Q^-1/2 falls
    # below pinv_singular_threshold.
    joint_weights: [2.0, 1.0, 1.0, 0.5, 0.5, 0.5, 0.5]
    pinv_singular_threshold: 0.05
    pinv_max_damping: 0.01
    # θ_m kept this far (rad) inside each joint limit, pushed off them through the null space.
    joint_limit_margin_rad: 0.05
    null_space_gain_per_s: 1.0
    # Joint torque feedforward (not in the paper; each impedance_state carries it, SAC adds it
    # to its pressure commands, params/sac.yaml joint_torque_feedforward_gain):
    # tau_ff = J^T (F*_a + load) + [g(theta_m) - g(theta_m at start) if gravity_feedforward]:
    # the torque that makes the hand push with F* on its impedance axes and carry the load the
    # task expects (ImpedanceReference.load_wrench), and the change of the arm's own gravity
    # load since the controller took over (at the start the joint loop holds the arm, so the
    # take-over stays bumpless).
    gravity_feedforward: true
    control_period_s: 0.01
/right_arm/impedance_controller:
  ros__parameters:
    arm: right
    mass: [100.0, 750.0, 5000.0, 10.0, 10.0, 10.0]
    damping: [900.0, 2130.0, 14200.0, 20.0, 20.0, 20.0]        # paper 0.9 2.13 14.2
    stiffness: [200.0, 1500.0, 10000.0, 10.0, 10.0, 10.0]      # paper 0.2 1.5 10
    impedance_axis: [true, true, true, false, false, false]    # F_r* = [0, 90, 0, *, *, *]
    force_ref: [0.0, 90.0, 0.0, 0.0, 0.0, 0.0]
    acceleration_of_error: true
    clik_gain_per_s: 20.0
    joint_weights: [2.0, 1.0, 1.0, 0.5, 0.5, 0.5, 0.5]
    pinv_singular_threshold: 0.05
    pinv_max_damping: 0.01
    joint_limit_margin_rad: 0.05
    null_space_gain_per_s: 1.0
    gravity_feedforward: true
    control_period_s: 0.01
