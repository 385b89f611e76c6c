"""Ground-station library and the `uvgcs` CLI: scripted dive missions, monitoring, logs and plots.

    from gcs_tools import Vehicle

    with Vehicle("udpout:127.0.0.1:14551") as vehicle:
        vehicle.arm()
        vehicle.set_mode("GUIDED")
        vehicle.goto_depth(5.0)
        vehicle.wait_arrival(5.0, timeout_s=60)

Packages, imports running one way: client (the Vehicle, the MAVLink protocols it speaks, its links, missions
and dive metrics) <- logs (tlog and MCAP reading, the Foxglove topics, plots) <- cli (`uvgcs`); simulator (the
launcher, the pytest plugin, the demo) imports client and logs. No module imports uvsitl or firmware_sim
(tests/gcs/test_standalone.py checks it), so the library flies a real ArduSub without the simulator, which
the simulator package starts as a child process. The protocols both sides share are client.zenoh_keys,
client.mavlink_json and logs.foxglove_topics.

The public API is __all__ (the Vehicle and its errors, missions and their files, the tlog reader, the
launcher), each name loaded from its module on first use (PEP 562): `import gcs_tools` alone loads neither
pymavlink nor zenoh, so what imports one piece (the pytest plugin, in every pytest session; uvsitl, the shared
protocols) pays for that piece only.
"""

# module -> the public names it defines
_PUBLIC: dict[str, tuple[str, ...]] = {
    "gcs_tools.errors": ("GcsError",),
    "gcs_tools.client.vehicle": ("Vehicle", "DEFAULT_URL"),
    "gcs_tools.client.protocol.errors": ("VehicleError", "VehicleTimeout", "LinkLost", "CommandRefused",
                                         "MissionRefused", "ParamError"),
    "gcs_tools.client.protocol.ardusub": ("ARDUSUB_MODES", "DepthState"),
    "gcs_tools.client.protocol.statustext": ("StatusText",),
    "gcs_tools.client.mission_item": ("MissionItem",),
    "gcs_tools.client.mission_file": ("MissionStep", "MissionFileError", "load_mission", "parse_mission",
                                      "to_mission_items"),
    "gcs_tools.logs.tlog_reader": ("read_tlog", "TlogError"),
    "gcs_tools.simulator.launcher": ("SitlProcess", "SitlStartError"),
}
_HOME = {name: module for module, names in _PUBLIC.items() for name in names}

__all__ = sorted(_HOME)


def __getattr__(name: str) -> object:
    """A public name, imported from its module the first time it is asked for (PEP 562)."""
    from importlib import import_module  # here, so the package's namespace holds only its API and submodules

    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(home), name)
    globals()[name] = value  # found directly from now on
    return value


def __dir__() -> list[str]:
    """The public names with what the module holds (submodules once imported), for dir() and completion."""
    return sorted({*globals(), *__all__})
