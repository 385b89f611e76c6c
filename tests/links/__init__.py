"""uvsitl.links: MAVLink over UDP, signing, Zenoh and Foxglove."""
