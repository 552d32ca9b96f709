# Reference for the task-space impedance controller, sent by the task layer.
#
# All quantities are expressed in the base frame named in header.frame_id.

# Time of the reference and the base frame it is expressed in.
std_msgs/Header header

# Desired end-effector pose y_d (position in m, orientation as unit quaternion).
geometry_msgs/Pose pose

# Desired end-effector twist (time derivative of y_d) in the base frame:
# linear in m/s, angular in rad/s.
geometry_msgs/Twist twist

# Reference contact wrench F*: force in N, torque in N*m, base frame.
geometry_msgs/Wrench force_ref

# Desired end-effector acceleration (second time derivative of y_d) in the base frame:
# linear in m/s^2, then angular in rad/s^2.
float64[6] accel

# Expected load on the hand, fed forward to the joints with F* but not part of the impedance
# law: the wrench the load adds to what the hand exerts on its environment (e.g. +z half the
# weight of a ball carried by two hands), N and N*m, base frame. Zero for none.
geometry_msgs/Wrench load_wrench
