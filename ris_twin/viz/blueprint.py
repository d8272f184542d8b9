"""The default layout of a ris_twin recording, built by ONE function: :func:`default_blueprint`."""
from __future__ import annotations

import rerun.blueprint as rrb

__all__ = ["default_blueprint"]


def default_blueprint(n_cabinets: int, *, measured: bool = True, twin: bool = True,
                      loop_bounds: tuple[float, float, float, float] | None = None) -> rrb.Blueprint:
    """3D scene large on the left, time series stacked on the right, alarms and the loop below.

    Args:
        n_cabinets: N (only sets the 3D eye distance: the platform is ~N x 0.75 m wide).
        measured: the run has a measured platform (adds the measured series to the plots' titles).
        twin: the run has the twin's samples (ball radii and cabinet accelerations views).
        loop_bounds: (x_min, x_max, y_min, y_max) of the loop view (cm, % g), e.g. robust ranges
            so that impact spikes do not flatten the loop; None lets the viewer fit everything.

    Returns:
        The blueprint (pass to ``RecordingStream.save(default_blueprint=...)``/``send_blueprint``).
    """
    span = max(2.5, 0.75 * n_cabinets + 2.0)
    eye = rrb.EyeControls3D(position=(0.9 * span, -1.6 * span, 1.4 * span), look_target=(0.0, 0.0, 0.8))
    scene = rrb.Spatial3DView(origin="world", name="Shake table (twin solid, measured wireframe)", eye_controls=eye)
    vs = " vs measured" if measured else ""
    plots: list[rrb.View] = [
        rrb.TimeSeriesView(origin="plots/displacement", name=f"Platform displacement u_long/u_trans [m]{vs}"),
        rrb.TimeSeriesView(origin="plots/rotation", name=f"Rotation theta [rad]{vs}"),
    ]
    if twin:
        plots += [
            rrb.TimeSeriesView(origin="plots/balls", name="Ball radii |r_i| vs lip r_max [m]"),
            rrb.TimeSeriesView(origin="plots/cabinet_accel", name="Cabinet |a_j| [g] vs 0.25/0.30/0.33 g (zoom out for impacts)",
                               axis_y=rrb.ScalarAxis(range=(0.0, 0.6))),
        ]
    plots += [
        rrb.TimeSeriesView(origin="plots/platform_accel", name=f"Platform a_long [g]{vs}",
                           axis_y=rrb.ScalarAxis(range=(-0.6, 0.6))),
        rrb.TimeSeriesView(origin="plots/table", name="Table (LVDT) displacement [m], acceleration [g]"),
    ]
    bottom = rrb.Horizontal(
        rrb.TextLogView(origin="alarms", name="Alarms"),
        rrb.Spatial2DView(origin="loop", name="a_long [% g] vs u_long [cm]",
                          visual_bounds=None if loop_bounds is None else
                          rrb.VisualBounds2D(x_range=loop_bounds[:2], y_range=loop_bounds[2:])),
        column_shares=[3, 2],
    )
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(scene, rrb.Vertical(*plots), column_shares=[3, 2]),
            bottom,
            row_shares=[3, 1],
        ),
        rrb.TimePanel(state="collapsed", timeline="time"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
        collapse_panels=False,
    )
