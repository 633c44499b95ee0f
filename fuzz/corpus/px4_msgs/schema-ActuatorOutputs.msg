uint64 timestamp
uint8 NUM_ACTUATOR_OUTPUTS = 16
uint8 NUM_ACTUATOR_OUTPUT_GROUPS = 4
uint32 noutputs
float32[16] output
