"""The thesis's figures and the per-run reports, each a PNG with its numbers in a data file.

- ``boundwalk figures``: thesis Figs. 3.2-5.13 (``thesis`` the registry and command, ``compute``
  and ``chains`` the numbers, ``draw`` and ``draw_levels`` the matplotlib drawing);
- ``boundwalk report``: the plots of one recorded run, thesis Fig. 5.10 among them (``report``
  the writer and command, ``report_data`` the numbers, ``report_draw`` the drawing).

The names below are imported on first use: ``import scenarios.figures`` loads neither numpy's
controllers nor matplotlib, and the command line imports matplotlib only to draw.
"""

from __future__ import annotations

__all__ = ["FIGURES", "ReportError", "make_figures", "make_report"]

_FROM = {"FIGURES": "thesis", "make_figures": "thesis", "make_report": "report",
         "ReportError": "report"}


def __getattr__(name: str):
    if name not in _FROM:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(f"{__name__}.{_FROM[name]}"), name)


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
