"""A sweep's table and what is written from it: summary.csv, summary.md and plots.

The table has one field per swept name, as written on the command line (``nn.eta``, ``seed``),
then the metrics in the order declared (the paper's diagrams: ``Ep``, ``Ev``, ``Ec``), ``diverged_at`` (s; NaN when the run
converged, empty in the CSV), ``terminated_at`` (s; when a block ended the run, e.g. an FMU's
terminateSimulation; NaN otherwise) and ``final_error``. The metrics of a configuration that
diverged or was ended are NaN: they were summed over part of the window only.
"""
from __future__ import annotations

import csv
import html
import json
import math
import numbers
from pathlib import Path
from typing import Any

import numpy as np

from .plan import Plan


def _column_dtype(values: list) -> Any:
    if all(isinstance(v, numbers.Integral) and not isinstance(v, bool) for v in values):
        return np.int64
    if all(isinstance(v, numbers.Real) and not isinstance(v, bool) for v in values):
        return np.float64
    return f"U{max(len(_text(v)) for v in values)}"


def _text(value) -> str:
    return value if isinstance(value, str) else json.dumps(value)


def metric_names(plan: Plan) -> list[str]:
    return plan.metrics.names + ["diverged_at", "terminated_at", "final_error"]


def completed(table: np.ndarray) -> np.ndarray:
    """The rows that ran to the end: neither diverged nor ended by a block (a table made by
    hand may lack ``terminated_at``)."""
    done = np.isnan(table["diverged_at"])
    if "terminated_at" in table.dtype.names:
        done &= np.isnan(table["terminated_at"])
    return done


def build_table(plan: Plan, outcomes: dict) -> np.ndarray:
    """The structured array of a sweep from its chunks' outcomes (index -> ChunkOutcome)."""
    columns = [list(col) for col in zip(*plan.configs)]
    dtypes = [_column_dtype(col) for col in columns]
    dtype = [(n, t) for n, t in zip(plan.names, dtypes)] + [(m, np.float64) for m in metric_names(plan)]
    table = np.zeros(len(plan.configs), dtype=dtype)
    for name, col, t in zip(plan.names, columns, dtypes):
        table[name] = col if t in (np.int64, np.float64) else [_text(v) for v in col]
    for chunk in plan.chunks:
        outcome = outcomes[chunk.index]
        for m in metric_names(plan):
            table[m][chunk.positions] = outcome.values[m]
    return table


class SweepTable(np.ndarray):
    """A sweep's table where pandas is not installed: the structured array itself, which
    Jupyter shows as an HTML table, as it would a DataFrame; :meth:`to_pandas` makes one."""

    HTML_ROWS = 60  # longer tables show their first and last 30 rows, as pandas does

    def to_pandas(self):
        """The table as a pandas DataFrame (pandas is imported here, and only here)."""
        import pandas as pd

        return pd.DataFrame({name: np.asarray(self[name]) for name in self.dtype.names})

    def _repr_html_(self) -> str | None:
        if self.dtype.names is None or self.ndim != 1:
            return None  # a column or a scalar taken from the table: numpy's own repr
        rows = np.asarray(self)
        shown = list(range(len(rows)))
        if len(rows) > self.HTML_ROWS:
            half = self.HTML_ROWS // 2
            shown = shown[:half] + [-1] + shown[-half:]
        head = "".join(f"<th>{html.escape(n)}</th>" for n in self.dtype.names)
        body = []
        for i in shown:
            if i < 0:
                body.append(f"<tr><th>…</th>{'<td>…</td>' * len(self.dtype.names)}</tr>")
                continue
            cells = "".join(f"<td>{html.escape(_html_cell(v))}</td>" for v in rows[i])
            body.append(f"<tr><th>{i}</th>{cells}</tr>")
        return (f'<table class="blocks-sweep"><thead><tr><th></th>{head}</tr></thead>'
                f'<tbody>{"".join(body)}</tbody></table>'
                f"<p>{len(rows)} rows × {len(self.dtype.names)} columns</p>")


def _html_cell(value) -> str:
    if isinstance(value, (float, np.floating)):
        return "NaN" if math.isnan(value) else f"{float(value):.6g}"
    return _cell(value)


def as_frame(table: np.ndarray):
    """A pandas DataFrame of the table when pandas is installed, else the structured array
    as a :class:`SweepTable` (which Jupyter shows as a table too)."""
    try:
        import pandas as pd
    except ImportError:
        return table.view(SweepTable)
    return pd.DataFrame({name: table[name] for name in table.dtype.names})


def _cell(value) -> str:
    if isinstance(value, (float, np.floating)):
        return "" if math.isnan(value) else repr(float(value))
    if isinstance(value, np.integer):
        return str(int(value))
    return str(value)


def write_csv(table: np.ndarray, path: Path) -> Path:
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(table.dtype.names)
        for row in table:
            writer.writerow([_cell(v) for v in row])
    return path


def by_value(table: np.ndarray, axis: str, metric: str) -> list[dict]:
    """For each value of ``axis``: median, min and max of ``metric`` over the configurations
    with that value that ran to the end (the spread over seeds and the other axes), and how
    many of them diverged."""
    out = []
    for value in _unique(table[axis]):
        rows = table[table[axis] == value]
        ok = rows[metric][completed(rows)]
        out.append({"value": value.item() if hasattr(value, "item") else value, "n": len(rows),
                    "diverged": int(np.sum(~np.isnan(rows["diverged_at"]))),
                    "median": float(np.median(ok)) if len(ok) else math.nan,
                    "min": float(ok.min()) if len(ok) else math.nan,
                    "max": float(ok.max()) if len(ok) else math.nan})
    return out


def best_value(table: np.ndarray, axis: str, metric: str) -> dict | None:
    """The value of ``axis`` with the lowest median ``metric`` among those where no
    configuration diverged (None if every value had a divergence)."""
    stats = [s for s in by_value(table, axis, metric) if s["diverged"] == 0 and not math.isnan(s["median"])]
    return min(stats, key=lambda s: s["median"]) if stats else None


def _unique(column: np.ndarray) -> list:
    seen, out = set(), []
    for v in column.tolist():
        if v not in seen:
            seen.add(v)
            out.append(v)
    return sorted(out) if all(isinstance(v, (int, float)) for v in out) else out


def swept_axes(plan: Plan) -> list[str]:
    """Axes worth a plot and a table: every swept name with several values, except the seed."""
    return [n for j, n in enumerate(plan.names)
            if n != "seed" and len({json.dumps(c[j]) for c in plan.configs}) > 1]


def write_markdown(plan: Plan, table: np.ndarray, path: Path, metric: str) -> Path:
    n_div = int(np.sum(~np.isnan(table["diverged_at"])))
    n_ended = int(np.sum(~np.isnan(table["terminated_at"])))
    ended = f", {n_ended} ended by a block (metrics NaN)" if n_ended else ""
    lines = [f"# Sweep of {plan.diagram}", "",
             f"{len(table)} configurations over {', '.join(plan.names)} "
             f"in {len(plan.chunks)} batches; {n_div} diverged{ended}.",
             f"Metrics over t in [{plan.metrics.start:g}, {plan.metrics.stop:g}) s: "
             + ", ".join(f"{n} = Σ‖{e}‖²" for n, e in plan.metrics.exprs) + "."]
    ok = table[completed(table)]
    if len(ok):
        best = ok[np.argmin(ok[metric])]
        lines += ["", f"Lowest {metric}: {best[metric]:.4g} at "
                  + ", ".join(f"{n} = {_cell(best[n])}" for n in plan.names) + "."]
    for axis in swept_axes(plan):
        lines += ["", f"## {metric} against {axis}", "",
                  f"| {axis} | median {metric} | min | max | diverged |", "|---|---|---|---|---|"]
        for s in by_value(table, axis, metric):
            cells = " | ".join("–" if math.isnan(s[k]) else f"{s[k]:.4g}" for k in ("median", "min", "max"))
            lines.append(f"| {s['value']} | {cells} | {s['diverged']} of {s['n']} |")
        best = best_value(table, axis, metric)
        lines += ["", f"Best {axis}: {best['value']} (median {metric} {best['median']:.4g})." if best
                  else f"Every value of {axis} had a diverging configuration."]
    path.write_text("\n".join(lines) + "\n")
    return path


def plot_against(tables: dict[str, np.ndarray], axis: str, path: Path, *, metric: str,
                 title: str | None = None, mark: dict[str, float] | None = None) -> Path:
    """``metric`` against ``axis``, one line per table (e.g. per scheme): the median over the
    other axes (seeds), a band from min to max, values where a configuration diverged as crosses
    along the top, the best value as a star; ``mark`` draws a labelled vertical line per entry (e.g. the
    paper's η)."""
    from ..core.results import new_figure

    fig = new_figure(figsize=(10, 4.8))  # never pyplot: the caller's backend stays as it is
    ax = fig.subplots()
    logx = all(np.all(np.asarray(t[axis], float) > 0) for t in tables.values())
    for i, (label, table) in enumerate(tables.items()):
        stats = by_value(table, axis, metric)
        x = np.array([s["value"] for s in stats], float)
        med = np.array([s["median"] for s in stats])
        color = f"C{i}"
        ax.plot(x, med, "o-", ms=3, color=color, label=f"{label} (median)")
        ax.fill_between(x, [s["min"] for s in stats], [s["max"] for s in stats], color=color, alpha=0.2)
        div = [s for s in stats if s["diverged"]]
        if div:
            # along the top, one line of crosses per table
            ax.plot([s["value"] for s in div], [0.98 - 0.035 * i] * len(div), "x", color=color, ms=7, mew=2,
                    transform=ax.get_xaxis_transform(), clip_on=False,
                    label=f"{label}: diverged (some seeds)")
        best = best_value(table, axis, metric)
        if best:
            ax.plot([best["value"]], [best["median"]], "*", ms=14, color=color, mec="k",
                    label=f"{label}: best {axis} = {best['value']:.3g}")
    for label, value in (mark or {}).items():
        ax.axvline(value, color="grey", ls=":", lw=1)
        ax.annotate(label, (value, 0.02), xycoords=("data", "axes fraction"), fontsize="small",
                    rotation=90, color="grey")
    if logx:
        ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(axis)
    ax.set_ylabel(f"{metric} (band: min–max over seeds and other axes)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title(title or f"{metric} against {axis}")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


def write_all(plan: Plan, table: np.ndarray, folder: Path) -> list[Path]:
    """summary.csv, summary.md and one plot per swept axis (see :func:`swept_axes`)."""
    folder = Path(folder)
    metric = plan.metrics.names[0]  # the first declared: the one the summary ranks by
    paths = [write_csv(table, folder / "summary.csv"),
             write_markdown(plan, table, folder / "summary.md", metric)]
    label = Path(plan.diagram).stem
    for axis in swept_axes(plan):
        if table.dtype[axis].kind in "if":
            safe = axis.replace(".", "_")
            paths.append(plot_against({label: table}, axis, folder / "plots" / f"{metric}_vs_{safe}.png",
                                      metric=metric))
    return paths
