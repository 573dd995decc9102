<?xml version="1.0" encoding="UTF-8" ?>
<!--
  QoS and transports of the segway loop. Every service loads this file (dds.qos_file or
  qos_file in the config, or the qos-file option) and uses the profile family named by the qos-profile option:
  "<family>.participant" and "<family>.<topic>.<writer|reader>" for topic in state, command,
  safety. Change QoS or transports here without rebuilding.

  The deadline of every endpoint is set by the services from loop.deadline_us (state,
  command) and supervisor.status_period_us (safety), so that it follows the control period;
  everything else is here.

  Command topic: ownership SHARED. A hot-standby pair is arbitrated by the plant's command
  gate (loop.controllers, docs/faults.md), not by EXCLUSIVE ownership. The command *reader*
  keeps 16 samples: the topic is unkeyed, so every writer shares one instance, and with a
  depth of 1 a second controller's answer (or a flood of garbage) would overwrite a valid
  command before the listener reads it.
  Liveliness: none on the state and command topics (the DDS default, AUTOMATIC with an
  infinite lease). Their deadline already says when a writer stops, within a period or two,
  where a 100 ms lease said it 33 periods later; and Fast DDS 2.9.1 asserts a finite lease
  on every sample, one more wake-up of the participant's timed-event thread per sample in each
  process (docs/performance.md, "The liveliness lease dropped": 0.75x the bare round trip,
  a sixth less CPU at 5 kHz). The setpoint and safety topics keep MANUAL_BY_TOPIC, because in
  Fast DDS 2.9 AUTOMATIC/MANUAL_BY_PARTICIPANT are asserted for every writer of the process.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>segway_shm</transport_id>
        <type>SHM</type>

      </transport_descriptor>
      <transport_descriptor>
        <transport_id>segway_udp</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
        <!-- Initial announcements go to the ports of participant ids 0..31 on each peer (the
             default 4 is too few for a host with the services, a standby, a driver, tools and
             tests: two participants with ids of 4 or more never found each other once the
             shared-memory transport, which discovered them too, left the default family). -->
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>

    <!-- ===== family 'default': one host: UDP on loopback (data-sharing with dds.data_sharing) ===== -->
    <participant profile_name="default.participant">
      <rtps>
        <name>segway</name>
        <!-- One host. Data goes by UDP on loopback. The endpoint profiles below allow
             data-sharing (the states, the safety status, the setpoint; the commands' readers
             take none, see default.command.reader), but the services turn it off unless
             dds.data_sharing is true: in Fast DDS 2.9.1 a data-sharing reader's process killed
             while it holds its notification lock makes the writer's process throw and end
             (docs/faults.md, "A killed reader"). No shared-memory transport:
             in Fast DDS 2.9.1 its receive thread allocates once per sample (measured: ~1000
             a second on the plant's command thread whenever the commands came that way,
             0 over UDP), and the commands are the control path.
             Discovery (metatraffic) goes over UDP on the loopback interface only: with
             discovery on shared memory a restarted process waited about a second for the
             port a killed one left behind, over loopback UDP it is found in ~25 ms
             (docs/faults.md). Nothing leaves this host. -->
        <builtin>
          <!-- Restarts: a new participant is found by the others within one announcement
               period (they answer its initial announcements only on their own schedule; the
               default 3 s made a restarted controller wait ~2 s), and a dead one is dropped
               after the lease. docs/faults.md has the measurements. -->
          <discovery_config>
            <leaseDuration><sec>2</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>50000000</nanosec></leaseAnnouncement>
            <initialAnnouncements><count>10</count><period><sec>0</sec><nanosec>10000000</nanosec></period></initialAnnouncements>
            <!-- With dds.discovery_server (a CLIENT of fastdds discovery): how often a client
                 pings its servers until they answer. The default 450 ms made a joining
                 participant wait ~0.95 s for its first match; 50 ms: docs/deployment.md. -->
            <clientAnnouncementPeriod><sec>0</sec><nanosec>50000000</nanosec></clientAnnouncementPeriod>
          </discovery_config>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
        </builtin>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports><transport_id>segway_udp</transport_id></userTransports>
      </rtps>
    </participant>
    <data_writer profile_name="default.state.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="default.state.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_reader>
    <data_writer profile_name="default.command.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <ownership><kind>SHARED</kind></ownership>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="default.command.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>16</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <ownership><kind>SHARED</kind></ownership>
        <!-- No data-sharing into the command readers (the plant's, the supervisor's): in Fast
             DDS 2.9.1 a writer that laps its data-sharing pool while the reader's listener reads
             it crashes the reading process (SIGSEGV in DataSharingListener::process_new_data;
             found by tools/dev/soak.sh: a 10 kHz burst flood from a second host process killed the
             plant at its 2nd flood of 2, 2 floods of 3 in the soak; with this off, 12 of 12
             survived). Commands come by UDP on loopback instead (docs/faults.md has the cost).
             The segway/command writers keep it on: a reader that does not take it is served
             by the transport. -->
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_reader>
    <!-- segway/setpoint: a few tens of Hz from segway-drive. Reliable, newest only; the
         deadline (set in code: controller.drive.setpoint_timeout_ms) and MANUAL_BY_TOPIC
         liveliness (asserted by every write) say when the driver is gone. -->
    <data_writer profile_name="default.setpoint.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness>
          <kind>MANUAL_BY_TOPIC</kind>
          <lease_duration><sec>0</sec><nanosec>500000000</nanosec></lease_duration>
        </liveliness>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="default.setpoint.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness>
          <kind>MANUAL_BY_TOPIC</kind>
          <lease_duration><sec>0</sec><nanosec>500000000</nanosec></lease_duration>
        </liveliness>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_reader>
    <data_writer profile_name="default.safety.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness>
          <kind>MANUAL_BY_TOPIC</kind>
          <lease_duration><sec>0</sec><nanosec>500000000</nanosec></lease_duration>
        </liveliness>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="default.safety.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness>
          <kind>MANUAL_BY_TOPIC</kind>
          <lease_duration><sec>0</sec><nanosec>500000000</nanosec></lease_duration>
        </liveliness>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_reader>

    <!-- ===== family 'udp': UDPv4 only, no data-sharing: across hosts, or as a baseline ===== -->
    <participant profile_name="udp.participant">
      <rtps>
        <name>segway</name>
        <!-- UDPv4 restricted to loopback with unicast discovery. For a deployment across
             hosts, put the hosts' addresses in the interface white list of segway_udp and in
             initialPeersList. -->
        <builtin>
          <!-- Restarts: a new participant is found by the others within one announcement
               period (they answer its initial announcements only on their own schedule; the
               default 3 s made a restarted controller wait ~2 s), and a dead one is dropped
               after the lease. docs/faults.md has the measurements. -->
          <discovery_config>
            <leaseDuration><sec>2</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>50000000</nanosec></leaseAnnouncement>
            <initialAnnouncements><count>10</count><period><sec>0</sec><nanosec>10000000</nanosec></period></initialAnnouncements>
            <!-- With dds.discovery_server (a CLIENT of fastdds discovery): how often a client
                 pings its servers until they answer. The default 450 ms made a joining
                 participant wait ~0.95 s for its first match; 50 ms: docs/deployment.md. -->
            <clientAnnouncementPeriod><sec>0</sec><nanosec>50000000</nanosec></clientAnnouncementPeriod>
          </discovery_config>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
        </builtin>
        <defaultUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </defaultUnicastLocatorList>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports><transport_id>segway_udp</transport_id></userTransports>
      </rtps>
    </participant>
    <data_writer profile_name="udp.state.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="udp.state.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_reader>
    <data_writer profile_name="udp.command.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <ownership><kind>SHARED</kind></ownership>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="udp.command.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>16</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <ownership><kind>SHARED</kind></ownership>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_reader>
    <!-- segway/setpoint: a few tens of Hz from segway-drive. Reliable, newest only; the
         deadline (set in code: controller.drive.setpoint_timeout_ms) and MANUAL_BY_TOPIC
         liveliness (asserted by every write) say when the driver is gone. -->
    <data_writer profile_name="udp.setpoint.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness>
          <kind>MANUAL_BY_TOPIC</kind>
          <lease_duration><sec>0</sec><nanosec>500000000</nanosec></lease_duration>
        </liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="udp.setpoint.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness>
          <kind>MANUAL_BY_TOPIC</kind>
          <lease_duration><sec>0</sec><nanosec>500000000</nanosec></lease_duration>
        </liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_reader>
    <data_writer profile_name="udp.safety.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness>
          <kind>MANUAL_BY_TOPIC</kind>
          <lease_duration><sec>0</sec><nanosec>500000000</nanosec></lease_duration>
        </liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="udp.safety.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness>
          <kind>MANUAL_BY_TOPIC</kind>
          <lease_duration><sec>0</sec><nanosec>500000000</nanosec></lease_duration>
        </liveliness>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_reader>
  </profiles>
</dds>
