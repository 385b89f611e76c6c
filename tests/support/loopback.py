"""Free ports on 127.0.0.1, for the processes a test starts and the peers it opens."""

import socket


def free_port(kind: int = socket.SOCK_STREAM) -> int:
    """A 127.0.0.1 port (TCP; UDP with kind=socket.SOCK_DGRAM) nobody held a moment ago."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
