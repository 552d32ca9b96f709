# Current phase of the pick-and-place task sequencer.

uint8 IDLE=0
uint8 APPROACH=1
uint8 GRASP=2
uint8 LIFT=3
uint8 LOWER=4
uint8 RELEASE=5
uint8 RETRACT=6
uint8 DONE=7

# Time of this status message.
std_msgs/Header header

# Current phase, one of the constants above.
uint8 phase

# Human-readable name of the phase, e.g. "approach".
string label

# Time at which the current phase started.
builtin_interfaces/Time phase_start

# Progress within the current phase, 0..1 (dimensionless).
float64 progress
