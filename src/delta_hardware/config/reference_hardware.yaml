# The reference robot's drives and bus (delta_hardware.hardware_file): what delta_hardware needs to
# talk to three CiA 402 servo drives in cyclic synchronous torque. SI units, joint side, unless a
# key says otherwise. For a real robot copy this file and take each value from the drive's and the
# motor's data sheets; docs/commissioning.md says how to check the directions and zero offsets.
bus:
  interface: socketcan         # any python-can interface; sim-can replaces it with delta_hub
  channel: can0
  bitrate: 1000000             # bit/s
eds: delta_drive.eds           # the drives' EDS: a path relative to this file, or one shipped in delta_hardware/data
heartbeat_period: 0.01         # s, written to each drive's 0x1017 (producer heartbeat time)
heartbeat_timeout: 0.03        # s, a drive silent this long is lost: all three stop
boot_timeout: 5.0              # s, how long configure waits for a drive to answer
joints:                        # in the robot file's joint order
  - name: delta_joint_1
    node_id: 1
    encoder_increments: 131072   # per motor revolution (17 bit)
    gear_ratio: 10.0             # motor turns per joint turn
    direction: 1                 # +1: a positive motor turn is a positive joint angle; -1: the opposite
    zero_offset: 0               # increments (0x6064) at joint angle 0 (arm horizontal)
    rated_torque: 1.5            # N m at the motor (0x6076, written in mN m); target torque is in per mille of it
    position_limits: [-1.2, 1.5]   # rad: a state beyond them stops all three drives
    velocity_limit: 20.0         # rad/s: a state beyond it stops all three drives
    torque_limit: 15.0           # N m at the joint: commands are saturated here (0x6072 is set to it)
  - name: delta_joint_2
    node_id: 2
    encoder_increments: 131072
    gear_ratio: 10.0
    direction: 1
    zero_offset: 0
    rated_torque: 1.5
    position_limits: [-1.2, 1.5]
    velocity_limit: 20.0
    torque_limit: 15.0
  - name: delta_joint_3
    node_id: 3
    encoder_increments: 131072
    gear_ratio: 10.0
    direction: 1
    zero_offset: 0
    rated_torque: 1.5
    position_limits: [-1.2, 1.5]
    velocity_limit: 20.0
    torque_limit: 15.0
