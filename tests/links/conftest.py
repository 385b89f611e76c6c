"""Fixtures of the links' tests: a Zenoh session on the shared vehicle."""

from collections.abc import Iterator

import pytest
import zenoh

from gcs_tools.simulator.launcher import SitlProcess
from tests.support.zenoh_peers import peer_session


@pytest.fixture(scope="module")
def ground(sitl: SitlProcess) -> Iterator[zenoh.Session]:
    """A Zenoh peer session connected to the shared `sitl` where its ready line says it listens."""
    with peer_session(connect=sitl.ready["zenoh"].split(",")) as session:
        yield session
