# Topic /segway/state (DDS rt/segway/state), written by the plant every control period.
# The same fields in the same order as segway::msg::PlantState in idl/segway.idl.

# status_flags bits.
uint32 STATE_SAFE_STOP=1
uint32 STATE_COMMAND_STALE=2
uint32 STATE_VOLTAGE_SATURATED=4
uint32 STATE_SOLVER_FAILURE=8
uint32 STATE_LOCKSTEP=16
uint32 STATE_BACKEND_FAULT=32

uint64 plant_epoch
uint64 seq
int64 stamp_ns
float64 sim_time
float64[3] phi
float64[3] omega
float64 applied_voltage
int64 round_trip_ns
uint32 status_flags
uint32 controller_id
uint64 config_digest
