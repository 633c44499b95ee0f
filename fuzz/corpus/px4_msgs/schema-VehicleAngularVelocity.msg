uint32 MESSAGE_VERSION = 0

uint64 timestamp
uint64 timestamp_sample
float32[3] xyz
float32[3] xyz_derivative
