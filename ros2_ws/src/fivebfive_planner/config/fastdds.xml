<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The Fast DDS profile the project's processes run with (fivebfive_planner.ros.dds_profile selects it
  unless FASTRTPS_DEFAULT_PROFILES_FILE names another). One change from Fast DDS's defaults:
  reliable writers send a heartbeat every 50 ms instead of every 3 s. A reader in another process
  acknowledges samples only when a heartbeat asks, so with the default a writer that waits for its
  readers' acknowledgements (the simulation bridge in fast mode, docs/bridge.md) hears from them
  seconds late. Much shorter periods make readers ask for repairs of samples still in flight.
  Listed with the other upstream workarounds in docs/upstream.md.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <data_writer profile_name="fivebfive_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>50000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
