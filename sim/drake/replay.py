"""A standalone HTML replay of a validated throw: Drake's meshcat recording of push and glide.

The two Drake scenes are replayed, not re-simulated: a robot scene with the visual meshes is
posed at each frame from the robot scene's log (the push, release and braking) and then from
the glide scene's stone poses (the robot stays where it stopped), and a ``MeshcatVisualizer``
records every frame into a meshcat animation; ``Meshcat.StaticHtml()`` writes it as one file
that plays in a browser without a server. Meshcat binds a local port while this runs.
"""

from __future__ import annotations

import logging
import os

import numpy as np

from robots._validate import positive
from robots.params import PAPER_ROBOT, RobotSpec
from sim.drake._eigen import vec
from sim.drake.validate import ValidationReport
from sim.params import PAPER_SHEET, PAPER_STONE, Sheet, Stone

__all__ = ["replay_html", "write_replay_html"]


def _nearest(times: np.ndarray, t: float) -> int:
    k = int(np.searchsorted(times, t))
    if k >= len(times):
        return len(times) - 1
    if k > 0 and t - times[k - 1] < times[k] - t:
        return k - 1
    return k


def replay_html(
    report: ValidationReport,
    *,
    spec: RobotSpec = PAPER_ROBOT,
    sheet: Sheet = PAPER_SHEET,
    stone: Stone = PAPER_STONE,
    frames_per_second: float = 30.0,
) -> str:
    """The meshcat recording of ``report``'s throw as a standalone HTML page (a string).

    Args:
        report: A validation report (its execution log and glide poses are replayed).
        spec: The robot parameters the report was computed with.
        sheet: The sheet the report was computed with.
        stone: The stone parameters the report was computed with.
        frames_per_second: Frame rate of the recording [1/s].
    """
    from pydrake.geometry import Meshcat, MeshcatParams, MeshcatVisualizer, MeshcatVisualizerParams
    from pydrake.systems.framework import DiagramBuilder

    from sim.drake.robot import build_robot_scene

    positive("frames_per_second", frames_per_second)
    run, rest = report.execution, report.glide
    n_stones = rest.poses.shape[1]
    builder = DiagramBuilder()
    scene = build_robot_scene(
        n_stones, run.time_step_s, spec=spec, sheet=sheet, stone=stone, meshes=True, builder=builder
    )
    drake_log = logging.getLogger("drake")
    level = drake_log.level
    drake_log.setLevel(logging.WARNING)  # not "Meshcat listening ...": the page is the product
    try:
        meshcat = Meshcat(MeshcatParams(host="localhost", show_stats_plot=False))
    finally:
        drake_log.setLevel(level)
    params = MeshcatVisualizerParams(publish_period=1.0 / frames_per_second)
    visualizer = MeshcatVisualizer.AddToBuilder(builder, scene.scene_graph, meshcat, params)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_ctx = scene.plant.GetMyMutableContextFromRoot(context)
    vis_ctx = visualizer.GetMyContextFromRoot(context)
    instances = [s.body.model_instance() for s in scene.stones]
    meshcat.SetProperty("/Grid", "visible", False)
    meshcat.SetProperty("/Axes", "visible", False)
    meshcat.SetCameraPose(vec([1.0, -2.6, 3.2]), vec([6.5, 0.0, 0.0]))

    t_first, t_handoff, t_last = float(run.log_t[0]), run.handoff_time_s, float(rest.t[-1])
    frames = np.arange(t_first, t_last + 0.5 / frames_per_second, 1.0 / frames_per_second)
    visualizer.StartRecording(set_transforms_while_recording=False)
    for t in frames:
        if t <= t_handoff:
            scene.plant.SetPositions(plant_ctx, run.log_q[_nearest(run.log_t, t)])
        else:
            scene.plant.SetPositions(plant_ctx, run.log_q[-1])
            poses = rest.poses[_nearest(rest.t, t)]
            for instance, pose in zip(instances, poses, strict=True):
                scene.plant.SetPositions(plant_ctx, instance, pose)
        context.SetTime(t - t_first)
        visualizer.ForcedPublish(vis_ctx)
    visualizer.StopRecording()
    visualizer.PublishRecording()
    return meshcat.StaticHtml()


def write_replay_html(report: ValidationReport, path: str | os.PathLike, **kwargs) -> str:
    """Write :func:`replay_html` of ``report`` to ``path`` and return the path."""
    html = replay_html(report, **kwargs)
    path = os.fspath(path)
    with open(path, "w", encoding="utf-8") as f:
        f.write(html)
    return path
