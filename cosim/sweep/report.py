"""``sweep.html``: one self-contained page of a sweep's headline figures.

Figures are matplotlib ``Figure`` objects on the Agg canvas, embedded as
base64 PNG (the helpers of :mod:`cosim.report.figures`), with no external
reference:

* one swept axis: each headline figure against the swept value (a line for a
  numeric axis, points for text values); a point whose run did not finish is
  a red cross at the bottom of the plot, a check that failed a red ring;
* two or more axes: for each headline figure a heatmap over the first two axes
  (the first along x) when both take few distinct values, the cells
  annotated, the mean taken over the other axes (``k/n failed`` in a cell when
  some of its runs did not finish, ``FAIL`` when a check failed); when one of
  them is a range axis (random draws) or has many distinct values, a scatter
  of the first two axes coloured by the figure, failed runs as red crosses.

Then the table of every point with its status.
"""

from __future__ import annotations

import html
import math
from pathlib import Path

import numpy as np
import pandas as pd

from cosim.energy.evidence import FAILED
from cosim.report import fmt
from cosim.report.content import VERDICT_WORDS
from cosim.report.figures import png_base64, report_figure
from cosim.report.html import CSS
from cosim.sweep.headline import VERDICTS, block_figures, headline_figures

#: An axis with at most this many distinct values is shown as heatmap cells.
MAX_LEVELS = 16

_MORE_CSS = """
.figs { display: flex; flex-wrap: wrap; gap: 12px; }
.figs figure { flex: 1 1 520px; max-width: 560px; margin: 8px 0 16px 0; }
.wide { overflow-x: auto; }
td.ok { color: #1b5e20; font-weight: bold; }
td.bad { color: #b71c1c; font-weight: bold; white-space: pre-wrap; max-width: 420px; }
"""


def metrics(frame: pd.DataFrame) -> list[str]:
    """The columns plotted: the audit's margins and residuals, the block types'
    figures (:mod:`cosim.sweep.headline`), wall time."""
    blocks = block_figures()
    cols = [c for c in frame.columns if c.startswith(("margin_J:", "residual_J:"))]
    cols += [c for c in frame.columns if c.split(":")[0] in blocks]
    return cols + (["wall_time_s"] if "wall_time_s" in frame.columns else [])


def _unit(metric: str) -> str:
    """The column's unit ("" when unknown)."""
    figure = headline_figures().get(metric.split(":")[0])
    return figure.unit if figure else ""


def _label(metric: str) -> str:
    """The plot title: the column and its unit."""
    unit = _unit(metric)
    return metric + (f" [{unit}]" if unit else "")


def _caption(metric: str) -> str:
    """The figure caption: what the column means."""
    base, _, what = metric.partition(":")
    figure = headline_figures().get(base)
    return f"{figure.meaning if figure else base}{': ' + what if what else ''}"


def _numeric(series: pd.Series) -> bool:
    return pd.api.types.is_numeric_dtype(series) and not pd.api.types.is_bool_dtype(series)


def _levels(series: pd.Series) -> list:
    values = list(dict.fromkeys(series.tolist()))
    if _numeric(series):
        values = sorted(values)
    return values


def _check_of(metric: str) -> str | None:
    """``margin_J:g.c`` -> ``passed:g.c``."""
    return "passed:" + metric.partition(":")[2] if metric.startswith("margin_J:") else None


def _failed_check(frame: pd.DataFrame, metric: str) -> np.ndarray:
    col = _check_of(metric)
    if col is None or col not in frame.columns:
        return np.zeros(len(frame), bool)
    return (frame[col] == FAILED).fillna(False).to_numpy(bool)


def _fig_line(frame: pd.DataFrame, axis: str, metric: str) -> str:
    ok = (frame["status"] == "ok").to_numpy()
    numeric = _numeric(frame[axis])
    levels = _levels(frame[axis])
    x = (frame[axis].to_numpy(float) if numeric
         else np.array([levels.index(v) for v in frame[axis]], float))
    y = frame[metric].to_numpy(float)
    bad_check = _failed_check(frame, metric)
    with report_figure(figsize=(5.6, 3.8)) as fig:
        ax = fig.add_subplot()
        order = np.argsort(x[ok], kind="stable")
        xs, ys = x[ok][order], y[ok][order]
        ax.plot(xs, ys, "o-" if numeric and len(set(xs)) == len(xs) else "o",
                color="C0", ms=5, lw=1.4, label="run finished")
        if bad_check.any():
            ax.plot(x[bad_check], y[bad_check], "o", ms=11, mfc="none", mec="#c62828", mew=2,
                    label="check failed")
        if (~ok).any():
            ax.plot(x[~ok], np.zeros((~ok).sum()), "x", color="#c62828", ms=10, mew=2.5,
                    transform=ax.get_xaxis_transform(), clip_on=False,
                    label="run failed / timeout")
            ax.set_ylim(*ax.get_ylim())
        if metric.startswith("margin_J:") and ok.any():
            ax.axhline(0.0, color="0.3", lw=0.8)
        if not numeric:
            ax.set_xticks(range(len(levels)), [fmt(v) for v in levels])
        ax.set(xlabel=axis, ylabel=_unit(metric), title=_label(metric))
        ax.title.set_fontsize(10)
        ax.legend(fontsize=8, loc="best")
        return png_base64(fig)


def _fig_heatmap(frame: pd.DataFrame, axes: list[str], metric: str) -> str:
    ax_x, ax_y = axes[0], axes[1]
    xs, ys = _levels(frame[ax_x]), _levels(frame[ax_y])
    ok = (frame["status"] == "ok").to_numpy()
    timeout = frame["status"].astype(str).str.startswith("timeout").to_numpy()
    bad_check = _failed_check(frame, metric)
    value = np.full((len(ys), len(xs)), np.nan)
    late = np.zeros((len(ys), len(xs)), int)
    failed = np.zeros((len(ys), len(xs)), int)
    total = np.zeros((len(ys), len(xs)), int)
    checks = np.zeros((len(ys), len(xs)), int)
    col_x, col_y, y_all = frame[ax_x].tolist(), frame[ax_y].tolist(), frame[metric].to_numpy()
    cells: dict = {}
    for k in range(len(frame)):
        i, j = xs.index(col_x[k]), ys.index(col_y[k])
        total[j, i] += 1
        failed[j, i] += int(not ok[k])
        late[j, i] += int(timeout[k])
        checks[j, i] += int(bad_check[k])
        if ok[k] and np.isfinite(y_all[k]):
            cells.setdefault((j, i), []).append(float(y_all[k]))
    for (j, i), vals in cells.items():
        value[j, i] = float(np.mean(vals))
    # deferred with matplotlib itself (see cosim.report.figures.report_figure)
    import matplotlib
    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="#d9d9d9")
    with report_figure(figsize=(5.6, 4.0), layout="constrained") as fig:
        ax = fig.add_subplot()
        image = ax.imshow(np.ma.masked_invalid(value), origin="lower", aspect="auto", cmap=cmap)
        finite = value[np.isfinite(value)]
        mid = (finite.min() + finite.max()) / 2 if finite.size else 0.0
        # Cells within a few per cent of each other (margins of 15.00 and 15.04 J) read
        # alike in 4 digits: each then also says how far it is from the mean, in %.
        mean = float(np.mean(finite)) if finite.size else 0.0
        relative = finite.size > 1 and mean != 0.0 and \
            (finite.max() - finite.min()) < 0.05 * abs(mean)
        for j in range(len(ys)):
            for i in range(len(xs)):
                lines = []
                if np.isfinite(value[j, i]):
                    lines.append(fmt(value[j, i]))
                    if relative:
                        lines.append(f"{100 * (value[j, i] - mean) / abs(mean):+.2f} %")
                elif total[j, i] > failed[j, i]:   # runs finished, the figure is NaN
                    lines.append(_nan_text(metric))
                if checks[j, i]:
                    lines.append("FAIL" if total[j, i] == 1 else f"{checks[j, i]} FAIL")
                if failed[j, i]:
                    word = "timeout" if late[j, i] == failed[j, i] else "failed"
                    lines.append(word if total[j, i] == 1
                                 else f"{failed[j, i]}/{total[j, i]} {word}")
                if not lines:
                    continue
                dark = not np.isfinite(value[j, i]) or value[j, i] >= mid
                colour = "#b71c1c" if (failed[j, i] or checks[j, i]) and not np.isfinite(
                    value[j, i]) else ("black" if dark else "white")
                ax.text(i, j, "\n".join(lines), ha="center", va="center", fontsize=8,
                        color=colour, fontweight="bold" if failed[j, i] or checks[j, i]
                        else "normal")
        ax.set_xticks(range(len(xs)), [fmt(v) for v in xs])
        ax.set_yticks(range(len(ys)), [fmt(v) for v in ys])
        ax.grid(False)
        ax.set(xlabel=ax_x, ylabel=ax_y, title=_label(metric)
               + (f"\n(% from the mean of the cells, {fmt(mean)})" if relative else ""))
        ax.title.set_fontsize(10)
        if finite.size:
            fig.colorbar(image, ax=ax, shrink=0.9)
        return png_base64(fig)


def _nan_text(metric: str) -> str:
    """What a NaN of a finished run means: "never" for a time that never came, else "n/a"."""
    figure = headline_figures().get(metric.split(":")[0])
    return "never" if figure and figure.never else "n/a"


def _nan_note(frame: pd.DataFrame) -> str:
    """What "never" and "n/a" mean in the table of ``frame``."""
    figures = headline_figures()
    nevers = [figures[base].never for base in dict.fromkeys(c.split(":")[0] for c in frame.columns)
              if base in figures and figures[base].never]
    return "; ".join([f"never: {n}" for n in dict.fromkeys(nevers)]
                     + ["n/a: the run did not finish (its status says why)"]) + "."


def _fig_scatter(frame: pd.DataFrame, axes: list[str], metric: str) -> str:
    ax_x, ax_y = axes[0], axes[1]

    def coords(axis):
        if _numeric(frame[axis]):
            return frame[axis].to_numpy(float), None
        levels = _levels(frame[axis])
        return np.array([levels.index(v) for v in frame[axis]], float), levels

    x, lx = coords(ax_x)
    y, ly = coords(ax_y)
    ok = (frame["status"] == "ok").to_numpy()
    v = frame[metric].to_numpy(float)
    bad_check = _failed_check(frame, metric)
    with report_figure(figsize=(5.6, 4.0), layout="constrained") as fig:
        ax = fig.add_subplot()
        shown = ok & np.isfinite(v)
        points = ax.scatter(x[shown], y[shown], c=v[shown], cmap="viridis", s=36,
                            edgecolors="0.3", linewidths=0.5)
        if shown.any():
            fig.colorbar(points, ax=ax, shrink=0.9)
        if bad_check.any():
            ax.scatter(x[bad_check], y[bad_check], s=130, facecolors="none",
                       edgecolors="#c62828", linewidths=2, label="check failed")
        if (~ok).any():
            ax.scatter(x[~ok], y[~ok], marker="x", s=70, c="#c62828", linewidths=2.5,
                       label="run failed / timeout")
        if bad_check.any() or (~ok).any():
            ax.legend(fontsize=8, loc="best")
        if lx:
            ax.set_xticks(range(len(lx)), [fmt(t) for t in lx])
        if ly:
            ax.set_yticks(range(len(ly)), [fmt(t) for t in ly])
        ax.set(xlabel=ax_x, ylabel=ax_y, title=_label(metric))
        ax.title.set_fontsize(10)
        return png_base64(fig)


def figures(frame: pd.DataFrame, axes: list[str], continuous: tuple = ()
            ) -> list[tuple[str, str]]:
    """(caption, base64 PNG) of every headline figure over the swept axes.

    ``continuous``: axes drawn from a range (never shown as heatmap cells).
    """
    if not axes or frame.empty:
        return []
    cells = all(a not in continuous and len(_levels(frame[a])) <= MAX_LEVELS for a in axes[:2])
    out = []
    for metric in metrics(frame):
        if len(axes) == 1:
            png = _fig_line(frame, axes[0], metric)
        elif cells:
            png = _fig_heatmap(frame, axes, metric)
        else:
            png = _fig_scatter(frame, axes, metric)
        out.append((f"{_caption(metric)} ({metric})", png))
    return out


def _cell(column: str, value, finished: bool = True) -> tuple[str, str]:
    """(text, css class) of one table cell (``finished``: the run's status is ok)."""
    if column == "status":
        return str(value), "ok" if value == "ok" else "bad"
    if column.startswith(VERDICTS):
        if value is pd.NA or value is None or (isinstance(value, float) and math.isnan(value)):
            return "n/a", ""
        word = VERDICT_WORDS.get(str(value), str(value))
        return word, {"PASS": "pass", "FAIL": "fail"}.get(word, "unverified")
    if isinstance(value, (float, int, np.floating, np.integer)) and not isinstance(value, bool):
        if column in ("point", "seed"):
            return str(int(value)), "num"
        if math.isnan(float(value)):
            return (_nan_text(column) if finished else "n/a"), "num"
        return fmt(value), "num"
    return str(value), ""


def _table(frame: pd.DataFrame) -> str:
    out = ["<table>", "<tr>" + "".join(f"<th>{html.escape(str(c))}</th>" for c in frame.columns)
           + "</tr>"]
    for row in frame.itertuples(index=False, name=None):
        cells = []
        finished = dict(zip(frame.columns, row)).get("status") == "ok"
        for column, value in zip(frame.columns, row):
            text, cls = _cell(column, value, finished)
            cells.append(f'<td class="{cls}">{html.escape(text)}</td>' if cls
                         else f"<td>{html.escape(text)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</table>")
    return "\n".join(out)


def sweep_html(frame: pd.DataFrame, axes: list[str], info: dict) -> str:
    """The content of ``sweep.html``."""
    name = html.escape(Path(info.get("experiment") or "sweep").stem)
    ok = int((frame["status"] == "ok").sum())
    interrupted = int((frame["status"] == "interrupted").sum())
    timeouts = int(frame["status"].astype(str).str.startswith("timeout").sum())
    failed = len(frame) - ok - interrupted - timeouts
    facts = [f"experiment: {info.get('experiment')}",
             (f"{len(frame)} points: {ok} ok, {failed} failed, {timeouts} timed out, "
              f"{interrupted} interrupted"),
             ("random: " + f"{info.get('random')} points, seed {info.get('seed')}")
             if info.get("random") else f"full factorial grid, seed {info.get('seed')}"]
    for axis in axes:
        if axis in (info.get("ranges") or {}):
            lo, hi = info["ranges"][axis]
            facts.append(f"axis {axis}: uniform in [{fmt(lo)}, {fmt(hi)}]")
        else:
            facts.append(f"axis {axis}: {', '.join(fmt(v) for v in _levels(frame[axis]))}")
    if info.get("overrides"):
        facts.append("fixed overrides: " + ", ".join(f"{k}={v}" for k, v in
                                                     info["overrides"].items()))
    facts.append(f"scheduler: {info.get('scheduler')}, {info.get('workers')} workers, "
                 f"sweep wall time {fmt(info.get('wall_time_s'))} s"
                 + (f", per-run timeout {fmt(info['timeout_s'])} s"
                    if info.get("timeout_s") else ""))
    if len(axes) > 2:
        facts.append(f"heatmaps over {axes[0]} x {axes[1]}: mean over "
                     + ", ".join(axes[2:]))
    parts = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
             f"<title>Sweep: {name}</title>", f"<style>{CSS}{_MORE_CSS}</style>", "</head>",
             "<body>", f"<h1>Sweep: {name}</h1>"]
    if info.get("interrupted"):
        parts.append('<div class="banner">sweep interrupted (Ctrl-C): points not finished are '
                     'marked "interrupted"</div>')
    parts.append('<ul class="facts">' + "".join(f"<li>{html.escape(str(f))}</li>"
                                                for f in facts) + "</ul>")
    parts.append("<h2>Headline figures</h2>")
    shown = figures(frame, axes, tuple(info.get("ranges") or ()))
    if not shown:
        parts.append("<p>No figures: no swept axis or no point.</p>")
    parts.append('<div class="figs">')
    for title, png in shown:
        parts.append(f"<figure><figcaption>{html.escape(title)}</figcaption>"
                     f'<img alt="{html.escape(title)}" src="data:image/png;base64,{png}">'
                     "</figure>")
    parts.append("</div>")
    parts += ["<h2>Points</h2>", f'<p class="note">{html.escape(_nan_note(frame))}</p>',
              f'<div class="wide">{_table(frame)}</div>', "</body>", "</html>", ""]
    return "\n".join(parts)
