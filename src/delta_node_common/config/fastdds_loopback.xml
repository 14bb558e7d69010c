<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of the stack's processes in the default mode: this host only,
  at the socket level. Set by delta_node_common.middleware for every process of
  the stack (with ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT, so that rmw_fastrtps
  does not add a transport of its own: for LOCALHOST it adds a UDPv4 transport
  without an interface allow-list, whose sockets bind to every interface).

  Transports: shared memory first (the samples between processes on this host),
  and UDPv4 restricted to 127.0.0.1 (discovery and anything SHM cannot carry).
  The user-data locators are not listed: Fast DDS derives them from these two
  transports (a shared-memory port, and UDP on the allowed 127.0.0.1 only). A
  list holding only UDP 127.0.0.1 makes
  every sample go over UDP loopback with shared memory unused: measured with
  realtime bringup runs of 15 s (docs/performance.md), two pairs alternated,
  6.7 % of the periods missed and p99 1.57 ms over UDP against 3.6-4.7 % and
  1.30-1.34 ms over shared memory.
  Discovery is unicast over loopback: no multicast; each participant announces
  itself to the well-known ports of the first 32 participant ids of the domain on
  127.0.0.1 (a ROS 2 process on this host with the usual settings still sees the
  stack: it answers the announcement). No socket of the stack is bound to
  another address; test_network.py checks the sockets and attacks from a second
  host in a network namespace.

  The reliable-protocol timers are those of fastdds_network.xml (see there why).
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>delta_shm</transport_id>
      <type>SHM</type>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>delta_loopback_udp</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      <maxInitialPeersRange>32</maxInitialPeersRange>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="delta_loopback_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <metatrafficUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </initialPeersList>
      </builtin>
      <userTransports>
        <transport_id>delta_shm</transport_id>
        <transport_id>delta_loopback_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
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
