# State of all subsystems of the simple adaptive controller, published every control step.

# Time of the control step.
std_msgs/Header header

# One entry per subsystem (normally four, subsystem 1..4).
SacSubsystemState[] subsystems
