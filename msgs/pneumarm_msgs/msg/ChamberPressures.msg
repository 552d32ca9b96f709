# Absolute pressures of the pneumatic chambers, one entry per chamber.
#
# Used both for measured pressures (published by the plant / sensor side) and
# for pressure set points (published by the valve bridge). Both arrays have the
# same length; entry i of pressure_pa belongs to chamber name[i].

# Time of measurement (or of the set point) and the frame of the arm it belongs to.
std_msgs/Header header

# Chamber names, one per chamber, e.g. "left_s2_p3" (arm, segment, chamber).
string[] name

# Absolute chamber pressure in Pa (not gauge pressure).
float64[] pressure_pa
