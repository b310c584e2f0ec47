"""A sweep's table summarised: outcome counts, outcomes per axis value, and the envelope
figures over current speed x direction (docked share; minimum hull clearance as a heat map).

Reads only ``results.csv`` (pandas), so it works on a table that is still growing or was
left by an interrupted sweep.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np
import pandas as pd

from ship_gnc_sim.sweep import NUMBER_COLUMNS, scan_table, table_columns
from ship_gnc_sim.sweep_study import Study

DOCKED = "docked"
MAX_LISTED_VALUES = 12  # an axis with more distinct values (random draws) is not tabulated per value
DIRECT_BINS, SPEED_BINS = 12, 8  # cells of the envelope when the values are too many to list


def read_table(path: str | Path, study: Study | None = None) -> pd.DataFrame:
    """The result table, outcome names trimmed to the outcome (``collision: ...`` -> ``collision``).

    With ``study``: only its rows, one per case (``sweep.scan_table``: a garbage or a
    duplicated line is left out, never counted twice nor a crash of the summary); the lines
    left out are in ``frame.attrs["skipped"]`` (line number, why)."""
    if study is None:
        frame = pd.read_csv(path)
    else:
        text = Path(path).read_text(encoding="utf-8", errors="replace")
        columns = table_columns(study)
        scan = scan_table(text, columns, study)
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(columns)
        writer.writerows(cells for _, cells in sorted(scan.kept.values()))
        frame = pd.read_csv(io.StringIO(buffer.getvalue()), dtype={"case_id": str, "study": str})
        for name in NUMBER_COLUMNS:
            frame[name] = pd.to_numeric(frame[name], errors="coerce")
        frame.attrs["skipped"] = scan.skipped + scan.foreign
    frame["outcome"] = frame["outcome"].astype(str).str.split(":").str[0]
    return frame


def outcome_counts(frame: pd.DataFrame) -> pd.DataFrame:
    """Cases per outcome and their share."""
    counts = frame["outcome"].value_counts()
    return pd.DataFrame({"cases": counts, "share": (counts / max(len(frame), 1)).round(3)})


def per_axis(frame: pd.DataFrame, axes: list[str]) -> pd.DataFrame:
    """For each axis value (axes with few distinct values): cases, docked share, collisions,
    median time to dock, smallest hull clearance."""
    rows = []
    for axis in axes:
        if axis not in frame or frame[axis].nunique(dropna=False) > MAX_LISTED_VALUES:
            continue
        for value, group in frame.groupby(axis, dropna=False, sort=True):
            docked = group["outcome"] == DOCKED
            rows.append({"axis": axis, "value": value, "cases": len(group), "docked_share": round(docked.mean(), 3),
                         "collisions": int((group["outcome"] == "collision").sum()),
                         "time_to_dock_median_s": group.loc[docked, "time_to_dock_s"].median(),
                         "min_hull_clearance_m": group["min_hull_clearance_m"].min()})
    return pd.DataFrame(rows)


def summary_text(frame: pd.DataFrame, axes: list[str]) -> str:
    """The summary as it is printed: counts, then per axis value."""
    parts = [f"{len(frame)} cases", outcome_counts(frame).to_string()]
    table = per_axis(frame, axes)
    if not table.empty:
        parts.append(table.to_string(index=False, float_format=lambda v: f"{v:.3g}"))
    wall = frame["wall_s"].dropna()
    if len(wall):
        parts.append(f"case wall time: median {wall.median():.2f} s, max {wall.max():.2f} s")
    return "\n\n".join(parts)


def _cells(values: np.ndarray, bins: int, circular: bool) -> tuple[np.ndarray, np.ndarray]:
    """Cell edges and each value's cell index: one cell per distinct value when they are
    few, else ``bins`` equal cells (direction: around the circle)."""
    distinct = np.unique(values)
    if circular:
        if len(distinct) <= bins * 2:
            if len(distinct) == 1:
                edges = np.array([distinct[0] - 180.0, distinct[0] + 180.0])
            else:
                gaps = np.diff(np.append(distinct, distinct[0] + 360.0))
                half = gaps.min() / 2.0
                edges = np.concatenate([[distinct[0] - half], distinct + half])
            index = np.searchsorted(distinct, values)
            return edges, index
        edges = np.linspace(0.0, 360.0, bins + 1)
        return edges, np.clip(np.searchsorted(edges, values % 360.0, side="right") - 1, 0, bins - 1)
    if len(distinct) <= bins * 2:
        step = np.diff(distinct).min() if len(distinct) > 1 else max(abs(distinct[0]), 1.0)
        mids = (distinct[:-1] + distinct[1:]) / 2.0
        edges = np.concatenate([[max(distinct[0] - step / 2.0, 0.0)], mids, [distinct[-1] + step / 2.0]])
        return edges, np.searchsorted(distinct, values)
    edges = np.linspace(values.min(), values.max(), bins + 1)
    return edges, np.clip(np.searchsorted(edges, values, side="right") - 1, 0, bins - 1)


def envelope_grids(frame: pd.DataFrame) -> dict[str, np.ndarray]:
    """Per (speed cell, direction cell): docked share, smallest hull clearance (m), collisions
    and the number of cases (empty cells NaN)."""
    speed = frame["current_speed_mps"].to_numpy(float)
    toward = frame["current_toward_deg"].to_numpy(float)
    r_edges, ri = _cells(speed, SPEED_BINS, circular=False)
    t_edges, ti = _cells(toward, DIRECT_BINS, circular=True)
    shape = (len(r_edges) - 1, len(t_edges) - 1)
    docked = np.full(shape, np.nan)
    clearance = np.full(shape, np.nan)
    collisions = np.zeros(shape, int)
    cases = np.zeros(shape, int)
    outcome = frame["outcome"].to_numpy()
    hull = frame["min_hull_clearance_m"].to_numpy(float)
    for i in range(shape[0]):
        for j in range(shape[1]):
            cell = (ri == i) & (ti == j)
            cases[i, j] = int(cell.sum())
            if cases[i, j]:
                docked[i, j] = float(np.mean(outcome[cell] == DOCKED))
                collisions[i, j] = int(np.sum(outcome[cell] == "collision"))
                finite = hull[cell][np.isfinite(hull[cell])]
                clearance[i, j] = finite.min() if finite.size else np.nan
    return {"speed_edges": r_edges, "toward_edges": t_edges, "docked_share": docked,
            "min_hull_clearance_m": clearance, "collisions": collisions, "cases": cases}


def write_envelope_figures(frame: pd.DataFrame, out: Path, title: str) -> list[Path]:
    """``envelope_outcome.png`` (docked share, collisions marked x) and
    ``envelope_clearance.png`` (smallest hull clearance) on polar axes: angle = the direction
    the current sets toward (nautical, north up, clockwise), radius = its speed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grids = envelope_grids(frame)
    theta = np.radians(grids["toward_edges"])
    radius = grids["speed_edges"]
    paths = []
    panels = (("envelope_outcome.png", "docked_share", "share of cases docked", "RdYlGn", (0.0, 1.0)),
              ("envelope_clearance.png", "min_hull_clearance_m", "smallest hull clearance (m)", "viridis", None))
    for name, key, label, cmap, limits in panels:
        fig, ax = plt.subplots(subplot_kw={"projection": "polar"}, figsize=(6.4, 5.6))
        ax.set_theta_zero_location("N")
        ax.set_theta_direction(-1)
        grid = np.ma.masked_invalid(grids[key])
        vmin, vmax = limits if limits else (np.nanmin(grids[key]) if grid.count() else 0.0,
                                            np.nanmax(grids[key]) if grid.count() else 1.0)
        # quads are drawn with straight sides: split each direction cell so the arcs look round
        sub = max(1, math.ceil(96 / (len(theta) - 1)))
        fine = np.concatenate([np.linspace(a, b, sub, endpoint=False) for a, b in zip(theta[:-1], theta[1:])]
                              + [theta[-1:]])
        mesh = ax.pcolormesh(fine, radius, np.ma.repeat(grid, sub, axis=1), cmap=cmap, vmin=vmin, vmax=vmax,
                             shading="flat")
        centres_t = (theta[:-1] + theta[1:]) / 2.0
        centres_r = (radius[:-1] + radius[1:]) / 2.0
        for i, r in enumerate(centres_r):
            for j, t in enumerate(centres_t):
                if grids["collisions"][i, j]:
                    ax.text(t, r, "x", ha="center", va="center", fontsize=9, color="black")
        ax.set_ylim(0.0, radius[-1])
        fig.colorbar(mesh, ax=ax, label=label, pad=0.1)
        note = "x: a collision in the cell" if key == "docked_share" else "minimum over the cases in each cell"
        ax.set_title(f"{title}\ncurrent speed (m/s, radius) x set toward (deg)\n{note}", fontsize=9)
        path = Path(out) / name
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths
