"""The ground station's vehicle client (vehicle, over the MAVLink protocols of protocol/) and its links (UDP,
Zenoh), missions and dive metrics."""
