"""The default layout of a ris_twin recording, built by ONE function: :func:`default_blueprint`."""
from __future__ import annotations

import rerun.blueprint as rrb
from rerun.blueprint.components import AbsoluteTimeRange

__all__ = ["default_blueprint"]


def _time_panel(focus: tuple[float, float] | None, follow: bool = False) -> rrb.TimePanel:
    if follow:  # a live view: the cursor stays on the newest data (a file copied mid-run opens there too)
        return rrb.TimePanel(state="collapsed", timeline="time", play_state="following")
    if focus is None:
        return rrb.TimePanel(state="collapsed", timeline="time")
    lo, hi = (round(x * 1e9) for x in focus)
    return rrb.TimePanel(state="collapsed", timeline="time", time_selection=AbsoluteTimeRange(min=lo, max=hi))


def default_blueprint(n_cabinets: int, *, measured: bool = True, twin: bool = True,
                      loop_bounds: tuple[float, float, float, float] | None = None,
                      focus: tuple[float, float] | None = None, follow: bool = False,
                      forecast: bool = False) -> rrb.Blueprint:
    """3D scene large on the left, time series stacked on the right, alarms and the loop below.

    Args:
        n_cabinets: N (only sets the 3D eye distance: the platform is ~N x 0.75 m wide).
        measured: the run has a measured platform (adds the measured series to the plots' titles).
        twin: the run has the twin's samples (ball radii and cabinet accelerations views).
        loop_bounds: (x_min, x_max, y_min, y_max) of the loop view in its logged units (mm, -% g),
            e.g. robust ranges so that impact spikes do not flatten the loop; None lets the viewer
            fit everything.
        focus: (t0, t1) sample time (s) to mark in the time panel (a time selection: the seconds
            around the first impact or the peak). Rerun 0.41 has no blueprint field for the time
            cursor, and a looping selection does not move the cursor into it (tried), so the viewer
            still opens playing from the start; the static ball paths and peak pose of the 3D view
            show the response at any cursor. None: no selection.
        follow: a live view: the time cursor follows the newest data (``play_state`` following).
        forecast: the run has impact forecasts (adds the time-to-impact / peak lip offset view).

    Returns:
        The blueprint (pass to ``RecordingStream.save(default_blueprint=...)``/``send_blueprint``).
    """
    span = max(2.2, 0.75 * n_cabinets + 1.5)
    eye = rrb.EyeControls3D(position=(0.9 * span, -1.6 * span, 1.9 * span), look_target=(0.0, 0.0, 0.6))
    scene = rrb.Spatial3DView(origin="world", name="Shake table: twin (blue), measured (orange), largest |u| (red)", eye_controls=eye)
    vs = " vs measured" if measured else ""
    plots: list[rrb.View] = [
        rrb.TimeSeriesView(origin="plots/displacement", name=f"Platform displacement u_long/u_trans [m]{vs}"),
        rrb.TimeSeriesView(origin="plots/rotation", name=f"Rotation theta [rad]{vs}"),
    ]
    if twin:
        plots += [
            rrb.TimeSeriesView(origin="plots/balls", name="Balls: max(|r_i|, |q_i|) (lower, upper bowl) vs lip r_max [m]"),
            rrb.TimeSeriesView(origin="plots/cabinet_accel", name="Cabinet |a_j| [g] vs 0.25/0.30/0.33 g (zoom out for impacts)",
                               axis_y=rrb.ScalarAxis(range=(0.0, 0.6))),
        ]
    if forecast:
        plots.append(rrb.TimeSeriesView(origin="forecast",
                                        name="Forecast: time to impact [s], peak lip offset vs r_max [m]"))
    plots += [
        rrb.TimeSeriesView(origin="plots/platform_accel", name=f"Platform a_long [g]{vs}",
                           axis_y=rrb.ScalarAxis(range=(-0.6, 0.6))),
        rrb.TimeSeriesView(origin="plots/table", name="Table (LVDT) displacement [m], acceleration [g]"),
    ]
    bottom = rrb.Horizontal(
        rrb.TextLogView(origin="alarms", name="Alarms"),
        rrb.Spatial2DView(origin="loop", name="Loop: a_long [% g] (up) vs u_long [mm]; red: a ball past the lip",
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
        _time_panel(focus, follow),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
        collapse_panels=False,
    )
