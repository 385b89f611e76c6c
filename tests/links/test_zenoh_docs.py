"""The Python subscriber in docs/zenoh.md runs as pasted against a vehicle, and the tables name every field."""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import threading
import time

from tests.support.waiting import wait_until
from tests.support.zenoh_peers import DOC, SYSID, documented_fields, make, snapshot, wait_matched


def test_every_telemetry_field_is_documented():
    assert set(snapshot(0.0)) | {"version", "sysid"} <= documented_fields()


def test_the_pasteable_subscriber_prints_state_vehicles_telemetry_and_events(spawn, tmp_path):
    code = re.search(r"```python\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S).group(1)
    zt = make()
    script = tmp_path / "subscriber.py"
    script.write_text(code.replace("tcp/127.0.0.1:7447", zt.endpoints()[0]))
    zt.publish_telemetry(snapshot(0.0))
    proc = spawn([sys.executable, str(script)], stderr=subprocess.STDOUT)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True)
    reader.start()
    try:
        wait_matched(zt, "event")
        zt.publish_events([{"type": "arm", "time_s": 0.1, "text": "Arming motors", "severity": "INFO"}])
        t = 0.05
        while t < 100 and not any("depth=" in line for line in lines):
            zt.publish_telemetry(snapshot(t))
            t += 0.05
            time.sleep(0.01)
        assert wait_until(lambda: any("[arm] Arming motors" in line for line in lines))
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(10)
        reader.join(5)
        zt.close()
    text = "".join(lines)
    assert proc.returncode == 0, text
    assert "state: {'version': 1" in text
    assert f"vehicle uvsitl/{SYSID} up" in text
    assert re.search(rf"uvsitl/{SYSID}/telemetry: t=\d+\.\d\d s depth=\d+\.\d\d m mode=GUIDED", text)
