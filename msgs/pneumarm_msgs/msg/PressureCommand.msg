# Differential pressure command Delta P_c per twin cylinder.
#
# Each twin cylinder has two antagonistic chambers; delta_p_pa is the commanded
# pressure difference between them. Both arrays have the same length; entry i of
# delta_p_pa belongs to cylinder[i].

# Time the command was computed.
std_msgs/Header header

# Twin-cylinder names, one per cylinder.
string[] cylinder

# Commanded pressure difference Delta P_c in Pa.
float64[] delta_p_pa
