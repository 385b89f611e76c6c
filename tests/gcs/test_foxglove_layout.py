"""`uvsitl foxglove-layout`: a Foxglove layout whose four plots and table read fields the topics' schemas have."""

from __future__ import annotations

import json

from gcs_tools.logs.foxglove_topics import SCHEMAS, STATE
from uvsitl.cli import main as uvsitl


def panels(node: dict) -> list[dict]:
    if node.get("type") == "split":
        return [p for item in node["items"] for p in panels(item["content"])]
    return [node]


def test_the_layout_has_the_four_figures_and_the_state_table_on_real_fields(capsys):
    assert uvsitl(["foxglove-layout"]) == 0
    layout = json.loads(capsys.readouterr().out)
    assert layout["version"] == 1
    found = panels(layout["content"])
    plots = [p for p in found if p["panelType"] == "Plot"]
    assert [p["title"].split()[1] for p in plots] == ["4", "5", "6", "7"]
    assert [p["panelType"] for p in found if p["panelType"] != "Plot"] == ["Table"]
    fields = SCHEMAS[STATE]["properties"]
    for plot in plots:
        config = plot["config"]
        assert config["xAxisVal"] == "custom" and config["xAxisPath"]["value"] == f"{STATE}.time_s"
        for series in config["paths"]:
            topic, _, path = series["value"].partition(".")
            assert topic == STATE and path.split(".")[0] in fields, series


def write_states(path, states: list[dict]) -> None:
    from mcap.writer import Writer
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start()
        schema = writer.register_schema(STATE, "jsonschema", json.dumps(SCHEMAS[STATE]).encode())
        channel = writer.register_channel(STATE, "json", schema)
        for i, state in enumerate(states):
            writer.add_message(channel, i, json.dumps(state).encode(), i)
        writer.finish()


def test_the_layout_preview_draws_the_layouts_series_from_an_mcap(tmp_path):
    from gcs_tools.logs.layout_preview import main, preview_png, series_values
    fields = {name: 0.0 for name in SCHEMAS[STATE]["properties"]}
    states = [{**fields, "time_s": t, "depth_m": t / 2, "phi_mps": 0.1, "mode": "GUIDED", "armed": True,
               "thrust_min_n": None} for t in (0.0, 1.0, 2.0)]
    write_states(tmp_path / "run.mcap", states)
    assert series_values(states, "phi_mps.@negative") == [-0.1] * 3
    assert all(v != v for v in series_values(states, "thrust_min_n"))            # null is nan
    png = preview_png(tmp_path / "run.mcap", tmp_path / "out" / "layout.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    (tmp_path / "empty.mcap").write_bytes(b"not an mcap")
    assert main([str(tmp_path / "empty.mcap"), str(tmp_path / "x.png")]) == 2
    assert main([str(tmp_path / "missing.mcap"), str(tmp_path / "x.png")]) == 2
