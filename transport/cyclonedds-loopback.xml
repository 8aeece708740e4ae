<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS configuration that keeps all traffic on loopback (no multicast). Used by
     cdkf_transport when CYCLONEDDS_URI is not set and no explicit file is given. Server and
     clients must use the same configuration, or they never discover each other. -->
<CycloneDDS xmlns="https://cdds.io/config"><Domain Id="any">
  <General><Interfaces><NetworkInterface name="lo"/></Interfaces><AllowMulticast>false</AllowMulticast></General>
  <Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>
    <Peers><Peer address="127.0.0.1"/></Peers></Discovery></Domain></CycloneDDS>
