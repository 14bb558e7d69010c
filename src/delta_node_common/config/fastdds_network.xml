<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of the stack's processes in network mode (bringup.py with its
  network option, or DELTA_NETWORK=1 for nodes started by hand): Fast DDS's transports
  and discovery, with two reliable-protocol timers changed. The default mode uses
  fastdds_loopback.xml: the same timers (test_network.py keeps them equal) plus
  a loopback-only transport.
  rmw_fastrtps still applies each topic's ROS QoS (reliability, durability,
  history) over these profiles; only the reliable protocol's timers change.

  Why: with Fast DDS's defaults every sample written to a reliable reader
  re-arms the writer's NACK-suppression timer (duration 0) and every received
  heartbeat the reader's ACKNACK timer (5 ms); each re-arm wakes the
  participant's event thread, which then contends with the publishing thread
  for the writer's mutex. Measured by scripts/middleware_report.py (lockstep
  bringup, 10 s): the plant's event thread woke 8,147 times a second
  with Fast DDS's defaults and 124 times with the values below; CPU per control
  step (all processes, start-up included) 894 against 766 us, lockstep 1,726
  against 2,087 steps/s. Cost: a sample lost on the wire is
  repaired up to 100 ms later instead of ~5 ms (on this host's shared-memory
  transport samples are not lost; across a network, lower these).
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="delta_default_writer" is_default_profile="true">
    <times>
      <nackSupressionDuration><sec>0</sec><nanosec>100000000</nanosec></nackSupressionDuration>
    </times>
  </data_writer>
  <data_reader profile_name="delta_default_reader" is_default_profile="true">
    <times>
      <heartbeatResponseDelay><sec>0</sec><nanosec>100000000</nanosec></heartbeatResponseDelay>
    </times>
  </data_reader>
</profiles>
