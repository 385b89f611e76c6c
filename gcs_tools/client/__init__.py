"""The ground station's vehicle client and its links (UDP, Zenoh), missions and dive metrics."""
