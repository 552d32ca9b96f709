# State of one subsystem of the simple adaptive controller (SAC).
#
# The arm is split into four subsystems, each controlled by its own SAC loop.
# All vectors of one subsystem have the length given by its inputs/outputs
# (one entry per joint in joint_names), except x_r, which has the order of the
# reference model.

# Subsystem number, 1..4.
uint8 subsystem

# Names of the joints of this subsystem, in the order of y, y_r, e, u.
string[] joint_names

# Measured plant output y (joint angles, rad).
float64[] y

# Output y_r of the reference model (rad).
float64[] y_r

# Output error e = y - y_r (rad).
float64[] e

# State x_r of the reference model.
float64[] x_r

# Input u_r of the reference model (rad).
float64[] u_r

# Adaptive part of the control output (Pa).
float64[] u_sac

# Integral part of the control output (Pa).
float64[] u_integral

# Control output u: the differential pressure command Delta P_c per cylinder (Pa).
float64[] u

# Shape of the adaptive gain matrices K_P and K_I.
uint32 gain_rows
uint32 gain_cols

# Proportional adaptive gain K_P, row-major, gain_rows * gain_cols entries.
float64[] gain_p

# Integral adaptive gain K_I, row-major, gain_rows * gain_cols entries.
float64[] gain_i
