"""delta_hardware: CiA 402 servo drives over CANopen for the Delta robot, simulated drives, the node delta_hardware."""
