"""The ground-station side of the firmware: MAVLink handlers, telemetry, streams, missions, FTP."""
