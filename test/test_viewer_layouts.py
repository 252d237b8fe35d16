"""The shipped viewer layouts (``config/foxglove_layout.json``, ``config/plotjuggler_layout.xml``)
read only topics and fields the nodes publish, and the demo records all of them (issue 15). The
layouts were not rendered here (no Foxglove or PlotJuggler on this machine): these checks are on
their structure, against the formats' sources (Foxglove/Lichtblick panel configs, PlotJuggler's
saved layouts)."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

from bearing_ros.analysis.status import status_name
from bearing_ros.commands.demo import recorded_topics
from bearing_ros.nodes.common import (HEALTH_LEVEL_TOPIC, HEALTH_SCALARS, SET_CLEARANCE_TOPIC,
                                      health_topic)

from conftest import REPO

PUBLISHED_FLOAT64 = {"/" + health_topic(n) for n in HEALTH_SCALARS} | {
    "/" + HEALTH_LEVEL_TOPIC, SET_CLEARANCE_TOPIC.replace("~", "/simulator")}
"""The ``std_msgs/Float64`` topics of a demo (nodes in the root namespace)."""
PUBLISHED = PUBLISHED_FLOAT64 | {"/vibration", "/vibration/meta", "/diagnostics"}


def panel_ids(node) -> list[str]:
    """The panel ids of a Foxglove mosaic layout tree."""
    if isinstance(node, str):
        return [node]
    assert set(node) >= {"direction", "first", "second"}, node
    assert node["direction"] in ("row", "column") and 0 < node["splitPercentage"] < 100
    return panel_ids(node["first"]) + panel_ids(node["second"])


def test_foxglove_layout_plots_published_topics() -> None:
    layout = json.loads((REPO / "config" / "foxglove_layout.json").read_text())
    assert set(layout) >= {"configById", "layout", "globalVariables", "userNodes",
                           "playbackConfig"}
    ids = panel_ids(layout["layout"])
    assert sorted(ids) == sorted(layout["configById"]) and len(set(ids)) == len(ids)
    plotted = set()
    for panel_id, config in layout["configById"].items():
        kind = panel_id.split("!")[0]
        assert kind in ("Plot", "DiagnosticStatusPanel", "DiagnosticSummary", "RawMessages")
        if kind == "Plot":
            assert config["xAxisVal"] in ("timestamp", "index")
            for path in config["paths"]:
                topic, _, field = path["value"].partition(".")
                assert topic in PUBLISHED and path["timestampMethod"] == "receiveTime", path
                assert field == "data" or (topic == "/vibration" and field == "data[:]"), path
                plotted.add(topic)
        elif kind == "RawMessages":
            assert config["topicPath"].split(".")[0] in PUBLISHED
        else:
            assert config["topicToRender"] == "/diagnostics"
    assert layout["configById"]["DiagnosticStatusPanel!health"]["selectedName"] == \
        status_name("/monitor")
    assert plotted >= PUBLISHED_FLOAT64  # every scalar topic has its plot


def test_plotjuggler_layout_plots_published_topics() -> None:
    root = ET.parse(REPO / "config" / "plotjuggler_layout.xml").getroot()
    curves = [c.get("name") for c in root.iter("curve")]
    assert curves and all(c.endswith("/data") for c in curves)
    assert {c.removesuffix("/data") for c in curves} == PUBLISHED_FLOAT64
    for splitter in root.iter("DockSplitter"):
        sizes = [float(x) for x in splitter.get("sizes").split(";")]
        assert len(sizes) == int(splitter.get("count")) == len(list(splitter))
        assert abs(sum(sizes) - 1) < 1e-6
    streamer = next(p for p in root.iter("plugin") if p.get("ID") == "ROS2 Topic Subscriber")
    selected = set(streamer.find("selected_topics").get("value").split(";"))
    assert selected >= PUBLISHED_FLOAT64 and selected <= PUBLISHED
    assert int(streamer.find("max_array_size").get("value")) == 100  # what the README says


def test_the_demo_records_what_the_layouts_plot() -> None:
    recorded = {t if t.startswith("/") else "/" + t for t in recorded_topics()}
    assert recorded >= PUBLISHED
