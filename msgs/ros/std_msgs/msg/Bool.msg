# A single boolean, e.g. /emergency_stop (true = stop).
bool data
