# Parameters of the simulated plant: both arms' pneumatic actuators, the chamber pressure
# loops, the ball and its contacts, the wrist force sensors. SI units, each in the key's name.
# The arms' geometry and masses come from the URDF (params/arm_description.yaml).
#
# The paper gives only the link lengths, the initial pressure P0 = 3.92e5 Pa and the ball
# (3.7 kg, 22 cm). Every other value here is ours; the comment beside it says why. A test
# checks that at every pose of the ball-handling task each actuator can hold its arm, half
# the ball and the 90 N grip with a margin of at least 1.5.
#
# Pressures are absolute. The paper's P0 = 3.92e5 Pa is 4 kgf/cm^2, read as gauge: halfway
# between the atmosphere and an 8 kgf/cm^2 (gauge) supply, so that the pressure command
# dPc = P2 - P0 = P0 - P1 of eq. (13) spans +-3.92e5 Pa either way.
/**:
  ros__parameters:
    dt_s: 0.001                 # plant step; the controllers run at 10 ms, the paper's period
    substeps: 2                 # 0.5 ms sub-steps keep the stiff pad contacts well resolved
    gravity_m_per_s2: 9.80665   # standard gravity, along -z of base_link

    pneumatics:
      atmosphere_pa: 101325.0   # standard atmosphere
      supply_pa: 885858.0       # 8 kgf/cm^2 gauge (784532 Pa) + atmosphere
      p0_pa: 493325.0           # the paper's 3.92e5 Pa gauge + atmosphere
      # The valve and its PID pressure loop, as the paper measured them: about first order,
      # 50-70 ms in the experiment, 200-300 ms for large steps (there the rate limit governs).
      time_constant_s: 0.06
      rate_limit_pa_per_s: 2.0e6
      # Initial chamber pressures: "hold_pose" sets each twin cylinder's pressure difference
      # to hold the initial pose against gravity (the paper's dP20 offset), "balanced" puts
      # every chamber at P0 (no torque: the arm sags until a controller acts).
      initial: hold_pose

    # Actuator of each subsystem j (the same on both arms). Twin cylinder torque on its
    # sprocket: tau = A1 * r * (P2 - P1) (eqs. 5-6 with A = 2 A1); A1 is the area of the two
    # cylinders' pistons on one pressure line. I_s = I_t + m_r r^2 (eq. 8).
    # Friction at each sprocket (cylinder seals and wheel): Coulomb, static (Stribeck peak)
    # and viscous; at the output of a 2-DOF actuator (eq. 9) Coulomb and viscous again.
    # Viscosity. The paper gives none. Seal and tube losses alone would be about a tenth of
    # the values below (0.8, 0.6 + 0.2, 0.3 + 0.1, 0.1 + 0.05 N*m*s/rad), and with them and
    # the measured 50-70 ms pressure lag the paper's SAC gains cannot be stable: the lag
    # takes more phase at the loops' crossover than H(s)'s 10 ms lead gives back, so only the
    # joint's own damping can hold the loop (roughly c > tau * A r * |K| per joint; see
    # nodes/sac_controller/DERIVATION.md, section 9.3). The paper's robot ran those gains
    # with that lag, so its effective damping (seals, chain, wheels and the throttled flow
    # of the valves) must have been of this order. We take ten times the seal-only values:
    # the smallest round factor with which the full plant holds and tracks under the
    # paper's gains with margin (x1 diverges, x2-x20 hold; nodes/control_stack/tests).
    actuators:
      s1:                                  # shoulder twin cylinder (theta_11)
        bore_m: 0.045                      # two 45 mm cylinders: 100 N*m at full dPc
        sprocket_radius_m: 0.040
        wheel_inertia_kg_m2: 0.0004        # I_t: steel sprocket and shaft
        rod_chain_mass_kg: 0.8             # m_r: two rods, pistons and the chain
        coulomb_nm: 1.5                    # seals of two cylinders, ~19 N each at r = 40 mm
        static_nm: 2.2                     # breakaway ~1.5x Coulomb, typical of pneumatic seals
        viscous_nm_s_per_rad: 8.0          # effective damping, see the note above
        output_coulomb_nm: 0.0             # no differential gear at the shoulder
        output_viscous_nm_s_per_rad: 0.0
      s2:                                  # 2-DOF actuator 1 (shoulder bend and roll)
        bore_m: 0.050                      # two 50 mm cylinders per twin: 99 N*m each
        sprocket_radius_m: 0.032
        wheel_inertia_kg_m2: 0.0003
        rod_chain_mass_kg: 0.9
        coulomb_nm: 1.2
        static_nm: 1.8
        viscous_nm_s_per_rad: 6.0
        output_coulomb_nm: 0.5             # bevel gear mesh of the differential
        output_viscous_nm_s_per_rad: 2.0
      s3:                                  # 2-DOF actuator 2 (elbow)
        bore_m: 0.032                      # 32 mm cylinders: 31 N*m per twin
        sprocket_radius_m: 0.025
        wheel_inertia_kg_m2: 0.0002
        rod_chain_mass_kg: 0.5
        coulomb_nm: 0.6
        static_nm: 0.9
        viscous_nm_s_per_rad: 3.0
        output_coulomb_nm: 0.3
        output_viscous_nm_s_per_rad: 1.0
      s4:                                  # 2-DOF actuator 3 (wrist)
        bore_m: 0.020                      # 20 mm cylinders: 9.8 N*m per twin
        sprocket_radius_m: 0.020
        wheel_inertia_kg_m2: 0.0001
        rod_chain_mass_kg: 0.3
        coulomb_nm: 0.25
        static_nm: 0.38
        viscous_nm_s_per_rad: 1.0
        output_coulomb_nm: 0.1
        output_viscous_nm_s_per_rad: 0.5
    friction:
      stribeck_velocity_rad_per_s: 0.02    # static peak decays to Coulomb over this speed
      smoothing_velocity_rad_per_s: 0.001  # tanh regularisation, handled implicitly (stable)
    stroke_stop:
      stiffness_nm_per_rad: 100000.0       # piston against the cylinder's end cap: very stiff
      damping_nm_s_per_rad: 1000.0         # the end cushion absorbs the impact

    # Joint angles at t = 0 (rad, chain order), both arms alike (mirror): pads facing the
    # ball's sides 10 cm off them, every joint at least 15 % of its range from a limit.
    initial_joint_positions_rad: [1.308, 0.534, -1.048, -1.495, -0.652, -0.788, 1.042]

    ball:
      mass_kg: 3.7                 # the paper's ball
      radius_m: 0.11               # 22 cm diameter
      inertia_factor: 0.4          # I = f m r^2: 0.4 a solid ball (a medicine ball is close)
      # The stand: three pins on a horizontal circle; the ball starts at rest on them, its
      # centre 0.104 m above the circle (about 0.40 m above the floor, in front of the torso).
      stand_pins:
        circle_centre_m: [0.70, 0.0, 0.296]
        circle_radius_m: 0.06
        pin_radius_m: 0.01
      floor_height_m: 0.0          # a dropped ball lands on the floor

    contact:
      stiffness_n_per_m: 50000.0   # rubber pad on a ball: 80 N squeeze ~ 1.6 mm
      damping_n_s_per_m: 300.0     # about 0.5 of critical for the ball on one pad
      friction_coefficient: 0.7    # rubber on a rubber ball
      tangential_stiffness_n_per_m: 30000.0   # elastic stick before slip (no creep)
      tangential_damping_n_s_per_m: 150.0
      # Spin of the ball about a pad's normal: the rubber pad touches the rubber ball over a
      # patch of about 2 cm across at the grip force, so spin meets torsional friction up to
      # mu * N * a (a = 1 cm here: 0.6 N*m at 90 N). Without it the two pad contacts are a
      # frictionless axle, and the ball swings about the grip axis under its own weight as
      # soon as the grip line passes a few mm off its centre.
      pad_spin_friction_radius_m: 0.01
      spin_slip_velocity_rad_per_s: 0.05
    drop:
      no_contact_time_s: 0.2       # out of both hands and off the stand this long: dropped

    sensor:                        # 6-axis F/T sensor at each wrist flange
      force_noise_n: 0.2           # standard deviation, white, per axis
      torque_noise_nm: 0.01
      force_bias_n: [0.0, 0.0, 0.0]
      torque_bias_nm: [0.0, 0.0, 0.0]
      lowpass_cutoff_hz: 100.0     # the sensor's own filter; 0 turns it off
      noise_seed: 1                # the noise is seeded: runs repeat exactly
