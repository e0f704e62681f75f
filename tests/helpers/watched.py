"""The small mission the tests that watch a vehicle fly (the monitor, Foxglove): two short
lanes with a skipped one between them and one box, over in well under a minute at speed 25."""

from __future__ import annotations

WATCHED = {
    "name": "watched", "seed": 4, "start": [-40.0, 30.0],
    "seabed": {"depth": 30.0},
    "targets": [{"kind": "box", "center": [40.0, 30.0], "size": [8.0, 4.0, 2.0], "yaw": 0.0}],
    "survey": {"area": [[0, 0], [0, 60], [80, 60], [80, 0]], "depth": 8.0,
               "lane_spacing": 60.0},
    "frontseat": {"handover_deadline": 5.0, "mission_timeout": 1500.0},
    "inspection": {"target_clearance": 10.0},
}
