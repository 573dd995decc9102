# Topic /segway/command (DDS rt/segway/command), written by a controller for each state it answers.
# The same fields in the same order as segway::msg::VoltageCommand in idl/segway.idl.
uint8 RIDER_OFF=0
uint8 RIDER_CONVERGING=1
uint8 RIDER_CONVERGED=2
uint8 RIDER_OUT_OF_RANGE=3
float64 voltage
uint64 state_seq
int64 state_stamp_ns
uint64 command_seq
uint32 controller_id
int64 received_ns
int64 sent_ns
uint64 config_digest
float64 rider_estimate_kg
float64 reference_speed
float64 reference_position
uint8 rider_status
