# State of the pressure bridge (dPc to chamber set points), published every control period.

uint8 ACTIVE=0
uint8 HOLDING=1
uint8 VENTING=2
uint8 STOPPED=3
uint8 LINK_LOST=4

# Time of the update.
std_msgs/Header header

# The mode, one of the constants above: ACTIVE follows commands, HOLDING keeps the last set
# points (no command for hold_timeout_s), VENTING ramps to P0 (vent_timeout_s); STOPPED is
# the latched emergency stop (/emergency_stop true): it ramps to P0 as VENTING does and
# ignores commands until /emergency_stop false. LINK_LOST is the latched stop for a lossy
# link (more than link_max_missing_fraction of the updates within link_window_s had no new
# command): it ramps to P0 as STOPPED does and ignores commands until /emergency_stop false.
uint8 mode

# Commands accepted and refused (NaN, wrong length, out of range) since start.
uint64 accepted
uint64 rejected

# Times the watchdog started holding and venting.
uint64 holds
uint64 vents

# Set points the valve backend failed to send.
uint64 backend_errors

# The chamber set points last sent, absolute Pa, in the order of /pressure_setpoints.
float64[] setpoints_pa
