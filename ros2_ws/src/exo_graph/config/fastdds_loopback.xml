<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The project's Fast DDS profile: DDS listens on the loopback interface only.

  env.sh points FASTRTPS_DEFAULT_PROFILES_FILE here (EXO_DDS_SCOPE=subnet leaves it unset).
  One UDPv4 transport, limited to 127.0.0.1, and no built-in transports: the domain's
  discovery and user ports (7400 + 250 * ROS_DOMAIN_ID + ...) and Fast DDS's default user
  ports (7000 + ...) are bound to 127.0.0.1 instead of 0.0.0.0. No shared-memory transport
  here: with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, rmw_fastrtps adds one itself (the data
  path between the graph's processes), and a second one would send every sample twice.
  rmw_fastrtps also adds a UDPv4 transport of its own; its send sockets are the only ones
  bound beyond loopback, and nothing reads them (docs/security.md).
  Every process of the project checks this file before it starts DDS and its own sockets
  after (exo_graph/dds.py): Fast DDS falls back to every interface when it cannot use a
  profile, and only logs it.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="exo_loopback" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
