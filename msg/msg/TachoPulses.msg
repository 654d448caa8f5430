# Once-per-revolution (or pulses_per_rev per revolution) tachometer pulses of one shaft.
# header.stamp: time of the end of the interval these pulses were collected over.
std_msgs/Header header
# Shaft: "pinion" or "wheel".
string shaft
# Pulses per shaft revolution.
uint32 pulses_per_rev
# Times of the pulses in the interval, on the simulation clock.
builtin_interfaces/Time[] pulse_times
