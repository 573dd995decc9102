# Topic /segway/setpoint (DDS rt/segway/setpoint), written by segway-drive.
# The same fields in the same order as segway::msg::DriveSetpoint in idl/segway.idl.

# mode values.
uint8 DRIVE_SPEED=0
uint8 DRIVE_POSITION=1

uint64 drive_epoch
uint64 seq
int64 stamp_ns
uint8 mode
float64 speed
float64 position
