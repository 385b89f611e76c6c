"""What the tests share: a real `uvsitl run` and a bare pymavlink ground station, the firmware rigs without sockets,
and the Zenoh, Foxglove and hostile-input helpers."""
