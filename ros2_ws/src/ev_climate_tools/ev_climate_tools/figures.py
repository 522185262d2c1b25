"""PNG figures of the case study (paper Figs. 6-8 plus the control inputs), from RunData.

Uses matplotlib's object API with the Agg canvas (no pyplot state, no display).
Every plot shades the door-open interval (darker) and the recovery window
[t_c, t_c + W] (lighter); where a door event exists a zoom on
[t_o - 60 s, t_c + W] of the first event is drawn beside or below the full run.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ev_climate_tools.metrics import CONTROLLERS, DEFAULT_WINDOW_S
from ev_climate_tools.trajectory import DoorWindow, RunData

#: Fixed colour per controller so every figure reads the same way.
COLORS = {"hierarchical": "tab:red", "single_layer": "tab:blue", "rule_based": "tab:green"}
SECTION_COLORS = ("tab:purple", "tab:orange", "tab:cyan", "tab:brown")
ZOOM_BEFORE_S = 60.0
DPI = 120

#: File names under <out>/figures/, in the order the report lists them.
FIGURE_FILES = {
    "section_temperatures": "fig6_section_temperatures.png",
    "section_temperatures_zoom": "fig6_section_temperatures_zoom.png",
    "section_gap": "fig7_section_gap.png",
    "mean_cabin": "fig8_mean_cabin.png",
    "coolant_split": "coolant_split.png",
    "section_airflows": "section_airflows.png",
}

Plotter = Callable[[Axes, str, RunData], None]


def _ordered(runs: dict[str, RunData]) -> list[tuple[str, RunData]]:
    """Runs in the paper's controller order."""
    return [(n, runs[n]) for n in CONTROLLERS if n in runs]


def _reference_windows(runs: dict[str, RunData]) -> list[DoorWindow]:
    """Door windows of the first run (hierarchical when present): all runs share the scenario."""
    ordered = _ordered(runs)
    return ordered[0][1].door_windows() if ordered else []


def zoom_range(windows: Sequence[DoorWindow], window_s: float) -> tuple[float, float] | None:
    """[t_o - 60 s, t_c + W] of the first door event [s], None without door events."""
    if not windows:
        return None
    return windows[0].t_open - ZOOM_BEFORE_S, windows[0].t_close + window_s


def shade_doors(ax: Axes, windows: Sequence[DoorWindow], window_s: float) -> None:
    """Shade each door-open interval and its recovery window."""
    for k, w in enumerate(windows):
        ax.axvspan(w.t_open, w.t_close, color="0.3", alpha=0.25, lw=0,
                   label="door open" if k == 0 else None)
        ax.axvspan(w.t_close, w.t_close + window_s, color="0.6", alpha=0.12, lw=0,
                   label=f"recovery window ({window_s:g} s)" if k == 0 else None)


def set_zoom(ax: Axes, xlim: tuple[float, float]) -> None:
    """Limit x to ``xlim`` and fit y to the lines' data inside it (matplotlib keeps the full-run y)."""
    ax.set_xlim(*xlim)
    inside = [
        np.asarray(line.get_ydata(), dtype=float)[(x >= xlim[0]) & (x <= xlim[1])]
        for line in ax.get_lines()
        if len(x := np.asarray(line.get_xdata(), dtype=float)) > 1
    ]
    vals = np.concatenate(inside) if inside else np.zeros(0)
    vals = vals[np.isfinite(vals)]
    if len(vals):
        lo, hi = float(vals.min()), float(vals.max())
        pad = 0.08 * (hi - lo) if hi > lo else (0.05 * abs(hi) or 0.05)  # flat line: relative pad
        ax.set_ylim(lo - pad, hi + pad)


def _new_figure(nrows: int, ncols: int, width: float, height: float) -> tuple[Figure, np.ndarray]:
    """A figure on an Agg canvas and its axes as a 2-D array."""
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig, np.atleast_2d(fig.subplots(nrows, ncols, squeeze=False))


def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, dpi=DPI)
    return path


def _set_setpoint(ax: Axes, runs: dict[str, RunData]) -> None:
    """Dashed set-point line when the runs know it."""
    sps = sorted({r.setpoint_c for r in runs.values() if r.setpoint_c is not None})
    for sp in sps:
        ax.axhline(sp, color="k", ls="--", lw=0.9, label=f"set point {sp:g} °C")


def section_temperatures(runs: dict[str, RunData], path: Path, window_s: float,
                         xlim: tuple[float, float] | None = None) -> Path:
    """Fig. 6: one subplot per section, one line per controller [degC]."""
    windows = _reference_windows(runs)
    fig, axes = _new_figure(2, 2, 11, 7)
    for i, ax in enumerate(axes.flat):
        shade_doors(ax, windows, window_s)
        _set_setpoint(ax, runs)
        for name, run in _ordered(runs):
            ax.plot(run.t, run.section_temps[:, i], color=COLORS[name], lw=1.2, label=name)
        ax.set_title(f"Section {i + 1}")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("temperature [°C]")
        if xlim:
            set_zoom(ax, xlim)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    title = "Section temperatures" + (" (zoom on the first door event)" if xlim else "")
    fig.suptitle(title)
    return _save(fig, path)


def _full_and_zoom(runs: dict[str, RunData], path: Path, window_s: float, title: str,
                   ylabel: str, plot: Plotter, setpoint: bool) -> Path:
    """Two rows (full run, zoom on the first door event) of the same per-controller plot."""
    windows = _reference_windows(runs)
    zoom = zoom_range(windows, window_s)
    fig, axes = _new_figure(2 if zoom else 1, 1, 10, 7 if zoom else 4)
    for row, ax in enumerate(axes[:, 0]):
        shade_doors(ax, windows, window_s)
        if setpoint:
            _set_setpoint(ax, runs)
        for name, run in _ordered(runs):
            plot(ax, name, run)
        if row == 1 and zoom:
            set_zoom(ax, zoom)
            ax.set_title("zoom on the first door event", fontsize=9)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title)
    return _save(fig, path)


def _plot_gap(ax: Axes, name: str, run: RunData) -> None:
    temps = run.section_temps
    ax.plot(run.t, temps.max(axis=1) - temps.min(axis=1), color=COLORS[name], label=name)


def _plot_mean(ax: Axes, name: str, run: RunData) -> None:
    ax.plot(run.t, run.mean_cabin, color=COLORS[name], label=name)


def _per_controller(runs: dict[str, RunData], path: Path, window_s: float, title: str,
                    ylabel: str, plot: Plotter) -> Path:
    """One row per controller, columns full run | zoom on the first door event."""
    ordered = _ordered(runs)
    zoom = zoom_range(_reference_windows(runs), window_s)
    ncols = 2 if zoom else 1
    fig, axes = _new_figure(len(ordered), ncols, 6 * ncols, 2.8 * len(ordered) + 0.6)
    for row, (name, run) in enumerate(ordered):
        for col in range(ncols):
            ax = axes[row, col]
            shade_doors(ax, run.door_windows(), window_s)
            plot(ax, name, run)
            if col == 1 and zoom:
                set_zoom(ax, zoom)
            ax.set_title(name + (" (zoom)" if col == 1 else ""), fontsize=9)
            ax.set_xlabel("time [s]")
            ax.set_ylabel(ylabel)
            ax.grid(alpha=0.3)
        axes[row, 0].legend(fontsize=7, loc="best")
    fig.suptitle(title)
    return _save(fig, path)


def _plot_coolant(ax: Axes, _name: str, run: RunData) -> None:
    """Applied split from /plant/coolant, else the command from /control/coolant_flows."""
    src = run.coolant if run.coolant.has("battery_flow_kg_s") else run.flow_command
    if not src.has("battery_flow_kg_s"):
        return
    ax.plot(src.t, src["battery_flow_kg_s"], color="tab:orange", label="m_b (battery)")
    ax.plot(src.t, src["cabin_flow_kg_s"], color="tab:blue", label="m_c (cabin)")


def _plot_airflows(ax: Axes, _name: str, run: RunData) -> None:
    """Applied section inflow air m_a,1..4 from /plant/cabin."""
    for i in range(run.section_airflows.shape[1]):
        ax.plot(run.t, run.section_airflows[:, i], color=SECTION_COLORS[i], label=f"m_a,{i + 1}")


def write_figures(runs: dict[str, RunData], fig_dir: Path,
                  window_s: float = DEFAULT_WINDOW_S) -> dict[str, Path]:
    """Write every figure into ``fig_dir``; returns figure key -> written path."""
    fig_dir.mkdir(parents=True, exist_ok=True)
    paths = {k: fig_dir / v for k, v in FIGURE_FILES.items()}
    zoom = zoom_range(_reference_windows(runs), window_s)
    written = {
        "section_temperatures": section_temperatures(runs, paths["section_temperatures"], window_s),
        "section_gap": _full_and_zoom(runs, paths["section_gap"], window_s,
                                      "Max - min section temperature gap", "gap [K]",
                                      _plot_gap, setpoint=False),
        "mean_cabin": _full_and_zoom(runs, paths["mean_cabin"], window_s,
                                     "Mean cabin temperature", "temperature [°C]",
                                     _plot_mean, setpoint=True),
        "coolant_split": _per_controller(runs, paths["coolant_split"], window_s,
                                         "Coolant split", "mass flow [kg/s]", _plot_coolant),
        "section_airflows": _per_controller(runs, paths["section_airflows"], window_s,
                                            "Section inflow air", "mass flow [kg/s]",
                                            _plot_airflows),
    }
    if zoom:
        written["section_temperatures_zoom"] = section_temperatures(
            runs, paths["section_temperatures_zoom"], window_s, xlim=zoom)
    return {k: written[k] for k in FIGURE_FILES if k in written}
