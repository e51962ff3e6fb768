"""Reports of a study: a Markdown and a CSV table, and three figures.

The table has one row per case, sorted by problem, method, N and solver. `table_rows` with
``times=False`` drops the columns that vary from run to run (times and memory), so that two
runs of one study (locally and on Dask, say) can be compared row by row.

Figures (matplotlib, drawn on `matplotlib.figure.Figure` objects so no pyplot state or GUI
backend is touched): a Pareto plot per problem (median solve time against relative objective
error, one marker per method, solvers by colour, the non-dominated cases joined by a line),
solve time against N (log-log, one line per method and solver), and the success rate per
method.
"""

from __future__ import annotations

import csv
import json
import math
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from .store import atomic_write
from .worker import RECORD_FIELDS

__all__ = [
    "COLUMNS",
    "TIME_COLUMNS",
    "table_rows",
    "markdown_table",
    "write_csv",
    "success_rates",
    "pareto_front",
    "plot_pareto",
    "plot_time_vs_N",
    "plot_success",
    "write_report",
]

# (header, record field, format)
COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("problem", "problem", "s"),
    ("method", "method", "s"),
    ("N", "N", "d"),
    ("solver", "solver", "s"),
    ("status", "status", "s"),
    ("objective", "objective", ".8g"),
    ("rel. error", "objective_rel_error", ".1e"),
    ("reference", "reference_kind", "s"),
    ("tf", "tf", ".6g"),
    ("iter", "iterations", "d"),
    ("final N", "final_N", "d"),
    ("vars", "n_variables", "d"),
    ("cons", "n_constraints", "d"),
    ("nnz J", "nnz_jacobian", "d"),
    ("nnz H", "nnz_hessian", "d"),
    ("resim defect", "resim_defect", ".1e"),
    ("build [s]", "build_time", ".3f"),
    ("solve [ms]", "solve_time", "ms"),
    ("IQR [ms]", "solve_time_iqr", "ms"),
    ("peak [MiB]", "peak_rss_mb", ".0f"),
)
TIME_COLUMNS = frozenset({"build [s]", "solve [ms]", "IQR [ms]", "peak [MiB]"})
_SORT = ("problem", "method", "N", "solver")


def _fmt(value: Any, fmt: str) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    if fmt == "s":
        return str(value)
    if fmt == "ms":
        return f"{1e3 * float(value):.3g}"
    if fmt == "d":
        return str(int(value))
    return format(float(value), fmt)


def _sorted(records: Iterable[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    return sorted(records,
                  key=lambda r: tuple(
                      str(r.get(k)).zfill(8) if k == "N" else str(r.get(k)) for k in _SORT))


def table_rows(records: Iterable[Mapping[str, Any]], times: bool = True) -> list[dict[str, str]]:
    """Formatted table rows, one per record, sorted; without times when `times` is False."""
    cols = [c for c in COLUMNS if times or c[0] not in TIME_COLUMNS]
    return [{h: _fmt(r.get(f), fmt) for h, f, fmt in cols} for r in _sorted(records)]


def markdown_table(records: Iterable[Mapping[str, Any]], times: bool = True) -> str:
    """The table as GitHub Markdown."""
    rows = table_rows(records, times)
    if not rows:
        return "(no results)\n"
    headers = list(rows[0])
    lines = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    lines += ["| " + " | ".join(row[h] for h in headers) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def write_csv(records: Iterable[Mapping[str, Any]], path: str | Path) -> Path:
    """Every field of every record as CSV (lists and dicts JSON-encoded)."""
    path = Path(path)
    with atomic_write(path, newline="") as fh:  # two studies writing at once: one whole file
        writer = csv.writer(fh)
        writer.writerow(RECORD_FIELDS)
        for r in _sorted(records):
            writer.writerow(
                [json.dumps(v) if isinstance(v, (list, dict)) else ("" if v is None else v)
                 for v in (r.get(k) for k in RECORD_FIELDS)]
            )
    return path


def success_rates(records: Iterable[Mapping[str, Any]]) -> dict[str, tuple[int, int]]:
    """``{"method solver": (successes, cases)}``, sorted by key."""
    counts: dict[str, list[int]] = defaultdict(lambda: [0, 0])
    for r in records:
        c = counts[f"{r.get('method')} {r.get('solver')}"]
        c[0] += bool(r.get("success"))
        c[1] += 1
    return {k: (v[0], v[1]) for k, v in sorted(counts.items())}


# -- figures --------------------------------------------------------------------------------
_MARKERS = "osD^v<>pP*Xh"
_ERROR_FLOOR = 1e-16


def _styles(records: Sequence[Mapping[str, Any]]) -> tuple[dict[str, str], dict[str, Any]]:
    from matplotlib import colormaps

    methods = sorted({str(r.get("method")) for r in records})
    solvers = sorted({str(r.get("solver")) for r in records})
    cmap = colormaps["tab10"]
    return (
        {m: _MARKERS[i % len(_MARKERS)] for i, m in enumerate(methods)},
        {s: cmap(i % 10) for i, s in enumerate(solvers)},
    )


def _panels(n: int, width: float = 4.2, height: float = 3.4) -> tuple[Any, list[Any]]:
    from matplotlib.figure import Figure

    ncols = min(3, max(1, n))
    nrows = math.ceil(max(n, 1) / ncols)
    fig = Figure(figsize=(width * ncols, height * nrows), layout="constrained")
    axes = [fig.add_subplot(nrows, ncols, i + 1) for i in range(max(n, 1))]
    return fig, axes


def _by_problem(records: Iterable[Mapping[str, Any]]) -> dict[str, list[Mapping[str, Any]]]:
    out: dict[str, list[Mapping[str, Any]]] = defaultdict(list)
    for r in _sorted(records):
        out[str(r.get("problem"))].append(r)
    return dict(out)


def _legend(fig: Any, markers: Mapping[str, str], colours: Mapping[str, Any],
            sizes: Mapping[int, float] | None = None) -> None:
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], ls="", marker=m, color="0.3", label=k) for k, m in markers.items()]
    handles += [Line2D([], [], ls="-", lw=6, color=c, label=k) for k, c in colours.items()]
    handles += [Line2D([], [], ls="", marker="o", color="0.3", markersize=math.sqrt(s),
                       label=f"N = {n}") for n, s in (sizes or {}).items()]
    if sizes is not None:
        handles.append(Line2D([], [], color="0.6", lw=1, label="non-dominated cases"))
    fig.legend(handles=handles, loc="outside right upper", fontsize="small")


def _mesh_sizes(records: Sequence[Mapping[str, Any]]) -> dict[int, float]:
    """Marker area per mesh size, growing with N (the Pareto plot's third dimension)."""
    meshes = sorted({int(r["N"]) for r in records})
    if len(meshes) == 1:
        return {meshes[0]: 40.0}
    return {n: 15.0 + 85.0 * i / (len(meshes) - 1) for i, n in enumerate(meshes)}


def pareto_front(points: Iterable[tuple[float, float]]) -> list[tuple[float, float]]:
    """The non-dominated ``(time, error)`` points, by increasing time (and decreasing error).

    A point is dominated when another is no slower and strictly more accurate, or faster
    and no less accurate.
    """
    front: list[tuple[float, float]] = []
    best = math.inf
    for t, e in sorted(points):
        if e < best:
            front.append((t, e))
            best = e
    return front


def plot_pareto(records: Iterable[Mapping[str, Any]], path: str | Path) -> Path:
    """Median solve time against relative objective error, one panel per problem.

    Only successful cases with a reference are drawn; errors below 1e-16 sit on 1e-16.
    Marker shape is the method, colour the solver, size the mesh (N; the legend lists the
    sizes, so no text labels pile up on nearby points). The non-dominated cases (no other
    case is both faster and more accurate) are joined by a grey step line.
    """
    records = [r for r in records if r.get("success") and r.get("objective_rel_error") is not None]
    groups = _by_problem(records)
    markers, colours = _styles(records)
    sizes = _mesh_sizes(records) if records else {}
    fig, axes = _panels(len(groups))
    for ax, (problem, rows) in zip(axes, groups.items()):
        pts = []
        for r in rows:
            t, e = float(r["solve_time"]), max(float(r["objective_rel_error"]), _ERROR_FLOOR)
            pts.append((t, e))
            ax.scatter(t, e, marker=markers[str(r["method"])], color=colours[str(r["solver"])],
                       s=sizes[int(r["N"])], alpha=0.85, edgecolors="white", linewidths=0.5,
                       zorder=3)
        front = pareto_front(pts)
        if len(front) > 1:
            ax.step(*zip(*front), where="post", color="0.6", lw=1, zorder=1,
                    label="non-dominated cases")
        ax.set(xscale="log", yscale="log", title=problem, xlabel="median solve time [s]",
               ylabel="relative objective error [-]")
        _log_ticks(ax)
        ax.grid(True, which="major", alpha=0.3)
    if not groups:
        axes[0].text(0.5, 0.5, "no successful case with a reference", ha="center",
                     transform=axes[0].transAxes)
    _legend(fig, markers, colours, sizes)
    return _save(fig, path)


def plot_time_vs_N(records: Iterable[Mapping[str, Any]], path: str | Path) -> Path:
    """Median solve time against N on log-log axes: colour, marker per method, line per solver."""
    from matplotlib import colormaps

    records = [r for r in records if r.get("success") and r.get("solve_time")]
    groups = _by_problem(records)
    markers, colours = _styles(records)
    cmap = colormaps["tab10"]
    method_colours = {m: cmap(i % 10) for i, m in enumerate(markers)}
    dashes = {s: ("-", "--", ":", "-.")[i % 4] for i, s in enumerate(colours)}
    from matplotlib.ticker import NullFormatter

    fig, axes = _panels(len(groups))
    for ax, (problem, rows) in zip(axes, groups.items()):
        lines: dict[tuple[str, str], list[tuple[int, float]]] = defaultdict(list)
        for r in rows:
            lines[(str(r["method"]), str(r["solver"]))].append(
                (int(r["N"]), float(r["solve_time"])))
        for (method, solver), pts in sorted(lines.items()):
            pts.sort()
            ax.plot(*zip(*pts), marker=markers[method], color=method_colours[method],
                    ls=dashes[solver], lw=1)
        meshes = sorted({int(r["N"]) for r in rows})
        ax.set(xscale="log", yscale="log", title=problem, xlabel="N (intervals)",
               ylabel="median solve time [s]")
        _log_ticks(ax)
        ax.set_xticks(meshes, [str(n) for n in meshes])
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.grid(True, which="major", alpha=0.3)
    if not groups:
        axes[0].text(0.5, 0.5, "no successful case", ha="center", transform=axes[0].transAxes)
    from matplotlib.lines import Line2D

    handles = [
        Line2D([], [], marker=markers[m], color=c, label=m) for m, c in method_colours.items()]
    handles += [Line2D([], [], ls=d, color="0.3", label=s) for s, d in dashes.items()]
    fig.legend(handles=handles, loc="outside right upper", fontsize="small")
    return _save(fig, path)


def _log_ticks(ax: Any) -> None:
    """At least two labelled ticks on each log axis of `ax`, and no minor-tick labels.

    An axis spanning less than three decades is labelled in plain numbers at 1 and 3 times
    the powers of ten (1, 2, 5 under 1.5 decades; 1, 1.5, 2, 3, 5, 7 under 0.8); a wider
    one keeps matplotlib's powers of ten.
    """
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    ax.autoscale_view()
    for axis, limits in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())):
        if axis.get_scale() != "log":
            continue
        lo, hi = sorted(limits)
        axis.set_minor_formatter(NullFormatter())
        if lo <= 0 or math.log10(hi / lo) >= 3.0:
            continue
        decades = math.log10(hi / lo)
        subs = ((1.0, 3.0) if decades >= 1.5 else (1.0, 2.0, 5.0) if decades >= 0.8
                else (1.0, 1.5, 2.0, 3.0, 5.0, 7.0))
        axis.set_major_locator(LogLocator(base=10.0, subs=subs))
        axis.set_major_formatter(FuncFormatter(lambda value, _pos: f"{value:.3g}"))


def plot_success(records: Iterable[Mapping[str, Any]], path: str | Path) -> Path:
    """Fraction of successful cases per method and solver, as bars."""
    from matplotlib.figure import Figure

    rates = success_rates(records)
    fig = Figure(figsize=(max(4.0, 0.8 * len(rates) + 2), 3.4), layout="constrained")
    ax = fig.add_subplot()
    names = list(rates)
    ax.bar(range(len(names)), [s / n for s, n in rates.values()], color="tab:blue")
    for i, (s, n) in enumerate(rates.values()):
        ax.annotate(f"{s}/{n}", (i, s / n), ha="center", xytext=(0, 2),
                    textcoords="offset points", fontsize=8)
    ax.set_xticks(range(len(names)), names, rotation=30, ha="right", fontsize=8)
    ax.set(ylim=(0, 1.1), ylabel="success rate", title="cases solved per method")
    return _save(fig, path)


def _save(fig: Any, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    return path


def write_report(
    records: Iterable[Mapping[str, Any]], out: str | Path, figures: bool = True, notes: str = ""
) -> dict[str, Path]:
    """Write ``results.md``, ``results.csv`` and (with `figures`) three PNGs to folder `out`.

    `notes` (Markdown: the machine, the command) goes under the title.

    Returns
    -------
    dict of str to Path
        ``markdown``, ``csv``, and ``pareto``, ``time_vs_N``, ``success`` with `figures`.
    """
    records = list(records)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ok = sum(bool(r.get("success")) for r in records)
    lines = [
        "# ocpkit bench results", "", *([notes, ""] if notes else []),
        f"{len(records)} cases, {ok} solved. Objective error: against the reference of the "
        "case's own discretization where one is published ('discrete'), else against the "
        "continuous optimum ('continuous'). Times: median over repeats of the solver's own "
        "clock.", "",
        markdown_table(records), "## Success rate per method", "",
        "| method solver | solved |", "|---|---|",
    ]
    lines += [f"| {k} | {s}/{n} |" for k, (s, n) in success_rates(records).items()]
    paths = {"markdown": out / "results.md", "csv": write_csv(records, out / "results.csv")}
    if figures:
        paths["pareto"] = plot_pareto(records, out / "pareto.png")
        paths["time_vs_N"] = plot_time_vs_N(records, out / "time_vs_N.png")
        paths["success"] = plot_success(records, out / "success.png")
        lines += ["", "![Pareto: solve time against objective error](pareto.png)", "",
                  "![Solve time against N](time_vs_N.png)", "", "![Success rate](success.png)"]
    failures = [r for r in _sorted(records) if not r.get("success")]
    if failures:
        lines += ["", "## Failures", ""]
        lines += [f"- {r['problem']} {r['method']} N={r['N']} {r['solver']}: {r.get('status')}: "
                  f"{str(r.get('reason') or '')[:300]}" for r in failures]
    with atomic_write(paths["markdown"]) as fh:
        fh.write("\n".join(lines) + "\n")
    return paths
