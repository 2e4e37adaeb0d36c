"""The blueprint of a run's Rerun recording: what a person sees first, in tabs.

1. overview: the robot and the cCoP in 3D beside every tracking error in its bound band;
2. disturbances and budget: each injected source beside its declared peak, the back-computed
   disturbance against u^_peak and the WBC error against its budget;
3. states and references: each true state beside its reference, the inputs;
4. WBC and MPC status: solve and tick times, fallbacks, stance, the 1 ms cCoP, MPC feasibility,
   and the text logs of mode and status changes.
"""

from __future__ import annotations

import rerun.blueprint as rrb

__all__ = ["blueprint"]


def _grid(views: list[tuple[str, str]], name: str) -> rrb.Grid:
    return rrb.Grid(*[rrb.TimeSeriesView(origin=path, name=title) for path, title in views],
                    name=name)


def blueprint(views: dict[str, list[tuple[str, str]]]) -> rrb.Blueprint:
    """Tabs from the (entity path, title) pairs of each group a recording has (``errors``,
    ``disturbances``, ``budget``, ``states``, ``wbc``, ``mpc``, ``text``)."""
    overview = [rrb.Spatial3DView(origin="world", name="robot and cCoP")]
    if views.get("errors"):
        overview.append(_grid(views["errors"], "tracking errors and bounds"))
    tabs = [rrb.Horizontal(*overview, column_shares=[3, 2][:len(overview)],
                           name="overview")]
    sources = [*views.get("disturbances", []), *views.get("budget", [])]
    if sources:
        tabs.append(_grid(sources, "disturbances and budget"))
    if views.get("states"):
        tabs.append(_grid(views["states"], "states and references"))
    status = [*views.get("wbc", []), *views.get("mpc", [])]
    if status or views.get("text"):
        texts = [rrb.TextLogView(origin=path, name=title) for path, title in views.get("text", [])]
        tabs.append(rrb.Vertical(_grid(status, "times and flags"), *texts,
                                 row_shares=[4, *[1] * len(texts)], name="WBC and MPC status"))
    return rrb.Blueprint(rrb.Tabs(*tabs), collapse_panels=True)
