"""The layout file for Lichtblick and Foxglove ("Import layout" / "Import from file"):

    python -m services.foxglove.layout                         # writes services/foxglove/venus-layout.json
    python -m services.foxglove.layout --namespace venus/pitch1 -o pitch1-layout.json

A top-down 3D view of the pitch (vision's world, the simulator's truth, our robot's field map),
the feed with vision's plates over it, plots of the ball and our robot, the referee's phase and
our strategy's state over time, and the referee's message. Every topic it names is a key of the
registry or a view channel of the bridge (tests/bridge checks it), in the namespace given.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from schemas import keys
from services.foxglove.bridge import view_channels

HERE = Path(__file__).resolve().parent
LAYOUT_FILE = HERE / "venus-layout.json"
OUR_ROBOT = "yellow-green"

_CAMERA_2D = {"perspective": False, "distance": 3.4, "phi": 0.0, "thetaOffset": 90.0, "target": [0.0, 0.0, 0.0],
              "targetOffset": [0.0, 0.0, 0.0], "targetOrientation": [0.0, 0.0, 0.0, 1.0], "fovy": 45.0,
              "near": 0.05, "far": 100.0}
_PUBLISH = {"type": "point", "poseTopic": "/move_base_simple/goal", "pointTopic": "/clicked_point",
            "poseEstimateTopic": "/initialpose", "poseEstimateXDeviation": 0.5, "poseEstimateYDeviation": 0.5,
            "poseEstimateThetaDeviation": 0.26179939}


def _plot(paths: list[tuple[str, str]]) -> dict:
    return {"paths": [{"value": v, "enabled": True, "timestampMethod": "receiveTime", "label": label}
                      for label, v in paths],
            "showXAxisLabels": True, "showYAxisLabels": True, "showLegend": True, "legendDisplay": "floating",
            "showPlotValuesInLegend": True, "isSynced": True, "xAxisVal": "timestamp", "sidebarDimension": 240}


def _robot(team: str, marker: str) -> str:
    return f'.robots[:]{{team=="{team}"}}{{marker=="{marker}"}}'


def layout(namespace: str = keys.DEFAULT_NAMESPACE, our_robot: str = OUR_ROBOT) -> dict:
    ns = keys.check_namespace(namespace)
    v = view_channels(ns)
    world, truth, referee = keys.WORLD.key(ns), keys.TRUTH.key(ns), keys.REFEREE.key(ns)
    team, marker = our_robot.split("-")
    config = {
        "3D!pitch": {
            "cameraState": _CAMERA_2D, "followMode": "follow-none", "followTf": "pitch",
            "scene": {"enableStats": False, "backgroundColor": "#14301c", "transforms": {"showLabel": False}},
            "transforms": {},
            "topics": {
                v["world_scene"]: {"visible": True},
                v["truth_scene"]: {"visible": True},
                v[f"grid_{our_robot}"]: {"visible": True, "colorField": "potential", "colorMode": "colormap",
                                         "colorMap": "turbo", "frameLocked": True},
            },
            "layers": {"grid": {"visible": False, "layerId": "foxglove.Grid"}},
            "publish": _PUBLISH, "imageMode": {},
        },
        "Image!feed": {
            "cameraState": _CAMERA_2D, "followMode": "follow-pose", "scene": {}, "transforms": {}, "topics": {},
            "layers": {}, "publish": _PUBLISH,
            "imageMode": {"imageTopic": v["feed_image"], "annotations": {v["feed_annotations"]: {"visible": True}},
                          "synchronize": False, "rotation": 0, "flipHorizontal": False, "flipVertical": False},
        },
        "Plot!ball": _plot([("ball x (vision)", f"{world}.ball.x"), ("ball y (vision)", f"{world}.ball.y"),
                            ("ball x (truth)", f"{truth}.ball.x"), ("ball y (truth)", f"{truth}.ball.y")]),
        "Plot!robot": _plot([(f"{our_robot} vx", f"{world}{_robot(team, marker)}.vx"),
                             (f"{our_robot} vy", f"{world}{_robot(team, marker)}.vy"),
                             (f"{our_robot} omega", f"{world}{_robot(team, marker)}.omega")]),
        "StateTransitions!match": {
            "paths": [{"value": f"{referee}.phase", "timestampMethod": "receiveTime", "label": "referee"},
                      {"value": f"{keys.STRATEGY_STATUS.key(ns, robot=our_robot)}.state",
                       "timestampMethod": "receiveTime", "label": f"strategy {our_robot}"}],
            "isSynced": True},
        "RawMessages!referee": {"topicPath": referee, "diffTopicPath": "", "diffMethod": "custom",
                                "diffEnabled": False, "showFullMessageForDiff": False},
    }
    mosaic = {
        "direction": "row", "splitPercentage": 55,
        "first": "3D!pitch",
        "second": {
            "direction": "column", "splitPercentage": 50,
            "first": "Image!feed",
            "second": {
                "direction": "row", "splitPercentage": 50,
                "first": {"direction": "column", "splitPercentage": 50, "first": "Plot!ball", "second": "Plot!robot"},
                "second": {"direction": "column", "splitPercentage": 40, "first": "StateTransitions!match",
                           "second": "RawMessages!referee"},
            },
        },
    }
    return {"configById": config, "globalVariables": {}, "userNodes": {}, "playbackConfig": {"speed": 1.0},
            "layout": mosaic}


def render(namespace: str = keys.DEFAULT_NAMESPACE, our_robot: str = OUR_ROBOT) -> str:
    return json.dumps(layout(namespace, our_robot), indent=2) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m services.foxglove.layout", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--namespace", default=keys.DEFAULT_NAMESPACE, help=f"default {keys.DEFAULT_NAMESPACE}")
    p.add_argument("--our-robot", default=OUR_ROBOT, help=f"the robot plotted (default {OUR_ROBOT})")
    p.add_argument("-o", "--output", default=str(LAYOUT_FILE), help="where to write it")
    args = p.parse_args(argv)
    Path(args.output).write_text(render(args.namespace, args.our_robot))
    print(args.output)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
