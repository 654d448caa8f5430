# Ground truth of the simulated gearbox: on its own topic, never inside the sensor messages.
std_msgs/Header header
# Pinion (input) shaft speed, r/min.
float64 pinion_speed_rpm
# Wheel (output) shaft speed, r/min.
float64 wheel_speed_rpm
# Wear level N_s: mesh cycles of each pinion tooth.
float64 wear_cycles
# Mesh frequency z1 n / 60, Hz.
float64 mesh_frequency_hz
# Time-varying mesh stiffness at this instant, N/m (normal line of action).
float64 mesh_stiffness_n_per_m
# Dynamic transmission error x_n (dynamic mesh displacement along the normal line of action), m.
float64 dynamic_transmission_error_m
# Mesh force F_m, N.
float64 mesh_force_n
# Load-weighted mean friction coefficient.
float64 friction_coefficient
# Motion class: "period-1", "period-2", ..., "quasi-periodic", "chaotic", or "unknown".
string motion
# Period of the motion in mesh periods (0 when not periodic or unknown).
uint32 period
