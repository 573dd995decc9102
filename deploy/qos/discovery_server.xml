<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The Fast DDS discovery server of the segway loop (dds.discovery_server), started as
    fast-discovery-server -i 0 -l <address> -p <port> -x deploy/qos/discovery_server.xml
  (`fastdds discovery` is the same program behind a Python wrapper; kill the server itself,
  not the wrapper). The command line's id, address and port override this profile; what it
  adds is the timing: the server's own announcement period to its clients is 50 ms instead
  of 450 ms, and its lease matches the services' (2 s). With the defaults a participant that
  joined through the server saw its first match ~0.95 s after its start; with this (and the
  services' clientAnnouncementPeriod of 50 ms, segway_qos.xml) ~130 ms (docs/deployment.md).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="segway.discovery_server" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <discoveryProtocol>SERVER</discoveryProtocol>
            <leaseDuration><sec>2</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>50000000</nanosec></leaseAnnouncement>
            <clientAnnouncementPeriod><sec>0</sec><nanosec>50000000</nanosec></clientAnnouncementPeriod>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
