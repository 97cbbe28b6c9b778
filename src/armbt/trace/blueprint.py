"""The layout a recording opens with: one blueprint, the same in a saved file and in the live viewer."""

from __future__ import annotations

from .style import DEPTH_ENTITY, EYE_POSITION, EYE_TARGET, TIMELINE_TIME, WORLD_FRAME


def default_blueprint(depth: bool = False):
    """The layout a recording opens with (sent once, when the tracer opens its sinks).

    Left: the 3-D world (board, tags, blocks, arm, gripper path, camera frustum) seen from behind
    the arm, over the camera image with its detections and the text log. Right: the tree graph
    in status colours, the node-state lanes, the joints and (own scale) the gripper opening.
    With ``depth``, the depth image gets a view of its own (it is never drawn over the colour).
    """
    import rerun as rr
    import rerun.blueprint as rrb

    world = rrb.Spatial3DView(
        # the camera's image and boxes are the camera view's: drawn here they would only be a
        # thumbnail on the frustum (and a 2-D visualiser without its pinhole before calibration)
        name="world", origin="/world", contents=["+ /world/**", "+ /robot/**", "+ /transforms/**",
                                                 "- /world/camera/rgb", "- /world/camera/detections"],
        # the URDF's links and the world's entities meet in the world frame (see _start_urdf)
        spatial_information=rrb.SpatialInformation(target_frame=WORLD_FRAME),
        eye_controls=rrb.EyeControls3D(position=EYE_POSITION, look_target=EYE_TARGET, eye_up=[0.0, 0.0, 1.0]),
        # the URDF's boxes carry no fill mode: draw them solid, not as a see-through wireframe
        defaults=[rr.Boxes3D.from_fields(fill_mode="solid")],
        line_grid=False,
    )
    camera = rrb.Spatial2DView(name="camera", origin="/world/camera",
                               contents=["+ $origin/rgb", "+ $origin/detections"])
    images = [camera, rrb.Spatial2DView(name="depth", origin=DEPTH_ENTITY)] if depth else [camera]
    log = rrb.TextLogView(
        name="log", origin="/log",
        columns=rrb.TextLogColumns(
            timeline_columns=[rrb.encodings.TimelineColumn(TIMELINE_TIME)],
            text_log_columns=[rrb.encodings.TextLogColumn(kind, visible=kind != "EntityPath")
                              for kind in ("LogLevel", "Body", "EntityPath")]),
        rows=rrb.TextLogRows(filter_by_log_level=["INFO", "WARN", "ERROR"]),
    )
    # the whole run on the time axes, however long: a live stream otherwise leaves them on its last minute
    whole = rrb.archetypes.TimeAxis(view_range=rrb.TimeRange(start=rrb.TimeRangeBoundary.infinite(),
                                                             end=rrb.TimeRangeBoundary.infinite()))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(world, rrb.Horizontal(*images, log, column_shares=[2] * len(images) + [3]),
                         row_shares=[3, 2]),
            rrb.Vertical(
                rrb.GraphView(name="tree", origin="/tree/graph"),
                rrb.StateTimelineView(name="node states", origin="/tree/nodes", time_view=whole),
                rrb.Horizontal(
                    rrb.TimeSeriesView(name="joints (rad)", origin="/arm/joints", axis_x=whole),
                    rrb.TimeSeriesView(name="gripper opening (m)", origin="/arm/gripper", axis_x=whole,
                                       plot_legend=rrb.PlotLegend(visible=False)),
                    column_shares=[3, 2]),
                row_shares=[4, 4, 2],
            ),
            column_shares=[1, 1],
        ),
        rrb.TimePanel(timeline=TIMELINE_TIME, state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
    )
