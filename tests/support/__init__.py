"""What the tests share: a real `uvsitl run` and a bare pymavlink ground station (ground_station), the firmware
rigs without sockets (firmware_rig, fault_rig), the dive, load and hostile-input rigs, the Zenoh and Foxglove
clients, and the plumbing: commands run as a user runs them (processes), child processes whose output is waited
on (child), polling (waiting), free loopback ports (loopback) and the repository's paths (paths)."""
