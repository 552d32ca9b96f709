# Internal state of the task-space impedance controller, for logging and tuning.
#
# Every 6-vector pose below is [x, y, z, rx, ry, rz]: position in m followed by a
# rotation vector (axis times angle) in rad, all in the base frame named in
# header.frame_id.

# Time of the controller step and the base frame.
std_msgs/Header header

# Desired pose y_d from the task layer (m, rad).
float64[6] y_d

# Pose y_m of the impedance model, the reference handed to the joint-space loop (m, rad).
float64[6] y_m

# Pose error y_e between the impedance model output and the desired pose (m, rad).
float64[6] y_e

# Measured end-effector pose y from forward kinematics (m, rad).
float64[6] y

# Measured contact wrench F in the base frame: force in N, then torque in N*m.
float64[6] force

# Reference contact wrench F* in the base frame: force in N, then torque in N*m.
float64[6] force_ref

# Per task-space axis: true = impedance (compliant) axis, false = pure position
# axis (marked '*' in the paper).
bool[6] impedance_axis

# Names of the joints of theta_m and theta_m_dot, in order.
string[] joint_names

# Joint-space reference theta_m from the inverse kinematics of y_m (rad).
float64[] theta_m

# Time derivative of theta_m (rad/s).
float64[] theta_m_dot

# Damping lambda^2 used in the damped pseudo-inverse of the Jacobian; 0 when undamped.
float64 pinv_damping

# Joint torque feedforward tau_ff = J^T (F*_a + load) at theta_m (N*m), F*_a being F* on the
# impedance axes: what the joint loop may add so that the hand exerts F* and carries the load.
float64[] joint_torque_feedforward
