"""The vehicle's links: MAVLink over UDP with signing, Zenoh telemetry and MAVLink, Foxglove, and what they share
(the frame codec, the planes' rate and JSON)."""
