# The ranges of `pneumarm sweep`: what is uncertain on the real robot, each drawn for every
# run from the shipped plant (params/plant.yaml). Keys are dotted paths in the plant file's
# ros__parameters; `*` matches every key at its level, each match drawn on its own (the
# real robot's joints differ from each other). Draws: `uniform: [a, b]` the value itself (each
# element of an array), `scale: [a, b]` the shipped value times a factor, `seed: true` a
# fresh integer. The controllers are the shipped ones throughout: they know the nominal
# values only.
seed: 1
ranges:
  # The ball: the paper's 3.7 kg and 22 cm, as a ball of another batch or a worn one might be.
  ball.mass_kg: {uniform: [3.2, 4.2]}
  ball.radius_m: {uniform: [0.105, 0.115]}
  # Rubber on rubber, dry to dusty (0.7 shipped).
  contact.friction_coefficient: {uniform: [0.5, 0.9]}
  # Seal friction per subsystem: Coulomb 10-25 kPa on the piston area (low-friction to
  # standard seals; shipped 20 kPa), and the breakaway 1.2-2 times it (shipped 1.5: 30 kPa),
  # so that the breakaway spans the catalogues' 0.02-0.045 MPa minimum operating pressures
  # without pairing a standard seal's breakaway with a low-friction seal's sliding friction.
  actuators.*.seal_coulomb_pa: {uniform: [10000.0, 25000.0]}
  actuators.*.seal_breakaway_pa: {ratio_to: seal_coulomb_pa, uniform: [1.2, 2.0]}
  # The valves' size and the pressure loops: a valve of the next size down or up
  # (sonic conductance x0.7-1.3), the boards' gain +-20 %, the spool's speed.
  actuators.*.valve_sonic_conductance_dm3_per_s_bar: {scale: [0.7, 1.3]}
  pneumatics.board.kp_per_kpa: {scale: [0.8, 1.2]}
  pneumatics.valve.time_constant_s: {scale: [0.7, 1.5]}
  # Shop air from 0.6 to 0.8 MPa gauge (0.7 shipped), absolute.
  pneumatics.supply_pa: {uniform: [701325.0, 901325.0]}
  # The chamber pressure sensors' noise, and the wrist F/T sensors' noise and bias.
  pneumatics.board.sensor_noise_pa: {scale: [0.5, 2.0]}
  sensor.force_noise_n: {scale: [0.5, 2.0]}
  sensor.force_bias_n: {uniform: [-1.0, 1.0]}
  sensor.noise_seed: {seed: true}
