# A block of consecutive samples of one virtual piezoelectric accelerometer.
# header.stamp: time of the first sample (samples[0]); header.frame_id: the sensor location.
std_msgs/Header header
# Sensor name, e.g. "bearing1_radial".
string sensor_id
# Output sample rate, Hz.
float64 sample_rate
# Index of samples[0] in this sensor's stream since the start of the run (continuous).
uint64 first_sample_index
# Unit of the samples: "m/s^2".
string unit
# Sensitivity of the physical sensor, V per (m/s^2) (100 mV/g = 0.010197 V/(m/s^2)).
float64 sensitivity
# Accelerations, in `unit`, after the sensor chain (resonance, anti-alias, high-pass, noise, ADC).
float32[] samples
