# The pressure-driver bridge: pressure commands dPc of each twin cylinder (from the SAC
# controllers) to chamber set points, P1 = P0 - dPc, P2 = P0 + dPc (eq. 13), within the
# valves' range. Absolute pressures, Pa; see params/plant.yaml for why these values.
/**:
  ros__parameters:
    atmosphere_pa: 101325.0
    # The shop air of params/plant.yaml (0.7 MPa gauge); a test checks the two files agree.
    # On the robot: the supply regulator's setting. A set point above it is clamped here.
    supply_pa: 801325.0
    p0_pa: 493325.0
    # A command beyond +-max_delta_p_pa is refused (not clamped): it means a controller fault.
    max_delta_p_pa: 400000.0
    # How fast a chamber's set point may move; the valves' PID loops follow at about this.
    rate_limit_pa_per_s: 4.0e6
    # Watchdog. No valid command for hold_timeout_s: hold the last set points. For
    # vent_timeout_s: ramp every chamber to P0 at vent_rate_pa_per_s - balanced twin
    # cylinders, no actuator torque, the arm comes to rest against friction and its stops.
    # Before the first command (at start, after a release) it holds and never vents.
    hold_timeout_s: 0.05         # five control periods
    vent_timeout_s: 2.0          # a controller started again takes over within it (measured 0.1-0.3 s), a node frozen for a second too
    vent_rate_pa_per_s: 2.0e5    # P0 reached within about 2 s from any set point
    # The link, supervised: when more than link_max_missing_fraction of the updates within
    # the last link_window_s (while active) had no new command, stop for good: vent to P0 as
    # the emergency stop does, commands ignored until released. Between
    # what the two-host runs measured (README, "Two hosts"): about 3 % of the periods without
    # a new command at 2 % packet loss, where the ball is held, and about 20 % at 10 %,
    # where the joint loops, fed commands a period old or more, begin to oscillate.
    link_window_s: 1.0
    link_max_missing_fraction: 0.15
