"""The vehicle's links: MAVLink over UDP with signing, Zenoh telemetry and MAVLink, Foxglove."""
