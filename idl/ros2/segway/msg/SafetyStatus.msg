# Topic /segway/safety (DDS rt/segway/safety), written by the supervisor.
# The same fields in the same order as segway::msg::SafetyStatus in idl/segway.idl
# (reason: the IDL's char[64], NUL-terminated text, is uint8[64] here: the same 64 bytes).

# mode values.
uint8 MODE_RUN=0
uint8 MODE_DEGRADED=1
uint8 MODE_SAFE_STOP=2

uint8 mode
uint8[64] reason
int64 stamp_ns
uint64 last_state_seq
float64 controllability_margin
uint64 supervisor_epoch
uint64 reset_count
uint64 states_seen
uint64 commands_seen
uint32 state_deadline_misses
uint32 command_deadline_misses
uint32 liveliness_changes
uint32 controller_in_command
uint32 controllers_alive
uint64 config_digest
