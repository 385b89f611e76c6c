"""docs/security.md says what the code does: its Zenoh example is a configuration zenoh accepts, and it
restricts MAVLink over Zenoh's inputs to chosen peers."""

import re

import zenoh

from tests.support.paths import DOCS

DOC = DOCS / "security.md"


def test_the_zenoh_tls_and_access_control_example_is_accepted_by_zenoh():
    blocks = re.findall(r"```json5\n(.*?)```", DOC.read_text(), re.DOTALL)
    assert len(blocks) == 1
    conf = zenoh.Config.from_json5(blocks[0])
    assert '"enable_mtls":true' in conf.get_json("transport/link/tls").replace(" ", "")
    acl = conf.get_json("access_control").replace(" ", "")
    assert '"default_permission":"deny"' in acl
    assert '"uvsitl/*/mavlink/in"' in acl and '"cert_common_names":["pilot"]' in acl  # who may command
