<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS (2.14, ROS 2 Jazzy rmw_fastrtps) default participant profile of the comfort suite.
  Loaded through FASTRTPS_DEFAULT_PROFILES_FILE / FASTDDS_DEFAULT_PROFILES_FILE, which
  track_sim.rosenv sets for every node of the suite and its child processes.

  Same transports as Fast DDS' builtin ones (shared memory + UDPv4), only with deeper buffers, so a
  best-effort IMU stream survives a receiver that is not scheduled for a while (2 shared cores):
  * SHM: port_queue_capacity 512 -> 8192 descriptors (at 10 kmsg/s: 51 ms -> 0.8 s of backlog
    before a sample is dropped), segment_size 512 KiB -> 8 MiB (the writer's buffers that queued
    descriptors still refer to);
  * UDPv4: socket buffers 4 MiB (the kernel caps them at net.core.rmem_max / wmem_max), and only
    the loopback interface (as rmw_fastrtps' localhost-only mode does), so no locator of another
    interface is ever announced or sent to.
  Discovery is untouched: rmw_fastrtps applies ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST on top of
  this profile (no multicast metatraffic locators, 127.0.0.1 as the only initial peer).
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>comfort_shm</transport_id>
      <type>SHM</type>
      <segment_size>8388608</segment_size>
      <port_queue_capacity>8192</port_queue_capacity>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>comfort_udp</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
      <sendBufferSize>4194304</sendBufferSize>
      <receiveBufferSize>4194304</receiveBufferSize>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="comfort_suite_default" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>comfort_shm</transport_id>
        <transport_id>comfort_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
