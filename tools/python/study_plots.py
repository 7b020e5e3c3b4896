"""`study.py plot DIR`: heatmaps of a metric over two varied quantities (one panel per value of
a third), the best and worst runs, and the Sobol or Morris indices of a sensitivity study
(SALib), into DIR/_plots (which the dataset reader skips). docs/studies.md."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from study import META, PLOTS, read_results
from study_spec import StudyError


def _load(out: Path):
    meta_path = out / META
    if not meta_path.is_file():
        raise StudyError(f"{out} has no {META}: not a study directory")
    meta = json.loads(meta_path.read_text())
    table = read_results(out)
    return meta, table.to_pandas()


def _label(meta: dict, name: str) -> tuple[str, float, float]:
    """Axis label with the FMU's display unit, and the conversion to it (FMI 2.0 §2.2.2:
    display = factor·value + offset); in the SI unit for the names in [plot] si."""
    column = meta["columns"].get(name)
    if not column:
        return name, 1.0, 0.0
    if name in meta.get("plot", {}).get("si", []) or not column["display_unit"]:
        return (f"{name} ({column['unit']})" if column["unit"] else name), 1.0, 0.0
    return f"{name} ({column['display_unit']})", column["factor"], column["offset"]


def _metric_label(meta: dict, name: str) -> str:
    unit = meta["metrics"][name]["unit"]
    return f"{name} ({unit})" if unit and unit != "1" else name


def _axes_names(meta: dict, frame) -> tuple:
    plot = meta.get("plot", {})
    varied = [n for n in meta["varied"] if n in frame.columns]
    numeric = [n for n in varied if frame[n].dtype.kind == "f"]
    x = plot.get("x", numeric[0] if numeric else None)
    y = plot.get("y", numeric[1] if len(numeric) > 1 else None)
    rest = [n for n in varied if n not in (x, y)]
    panels = plot.get("panels", rest[0] if rest else None)
    return x, y, panels


def heatmaps(meta: dict, frame, out: Path) -> list:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x, y, panels = _axes_names(meta, frame)
    if x is None or y is None:
        return []
    plot = meta.get("plot", {})
    metrics = plot.get("metrics", list(meta["metrics"]))
    ok = frame[frame["status"].isin(["ok", "warning"])]
    if panels:
        present = list(dict.fromkeys(frame[panels]))
        order = meta.get("levels", {}).get(panels, [])
        panel_values = [v for v in order if v in present] + [v for v in present if v not in order]
    else:
        panel_values = [None]
    xs, ys = sorted(frame[x].unique()), sorted(frame[y].unique())
    x_label, xf, xo = _label(meta, x)
    y_label, yf, yo = _label(meta, y)
    written = []
    for metric in metrics:
        if metric not in frame.columns:
            continue
        values = ok[metric].astype(float)
        finite = values[np.isfinite(values)]
        low, high = (float(finite.min()), float(finite.max())) if len(finite) else (0.0, 1.0)
        figure, axes = plt.subplots(1, len(panel_values), figsize=(4.2 * len(panel_values) + 1.2, 4.4),
                                    squeeze=False, constrained_layout=True)
        image = None
        for axis, panel in zip(axes[0], panel_values):
            subset = ok if panel is None else ok[ok[panels] == panel]
            grid = np.full((len(ys), len(xs)), np.nan)
            cells = subset.groupby([y, x])[metric].mean()  # the mean over samples in a cell
            for (yv, xv), value in cells.items():
                grid[ys.index(yv), xs.index(xv)] = float(value)
            image = axis.imshow(grid, origin="lower", aspect="auto", cmap="viridis",
                                vmin=low, vmax=high, interpolation="nearest")
            if grid.size <= 120:
                for (i, j), value in np.ndenumerate(grid):
                    if np.isfinite(value):
                        colour = "white" if value < low + 0.5 * (high - low) else "black"
                        axis.text(j, i, f"{value:.3g}", ha="center", va="center", fontsize=7,
                                  color=colour)
            axis.set_xticks(range(len(xs)), [f"{xf * v + xo:.4g}" for v in xs],
                            rotation=45 if len(xs) > 8 else 0)
            axis.set_yticks(range(len(ys)), [f"{yf * v + yo:.4g}" for v in ys])
            axis.set_xlabel(x_label)
            axis.set_ylabel(y_label)
            if panel is not None:
                axis.set_title(f"{panels} = {panel}")
        figure.colorbar(image, ax=axes[0].tolist(), label=_metric_label(meta, metric))
        figure.suptitle(f"{meta['name']}: {meta['metrics'][metric]['description']}")
        path = out / f"heatmap_{metric}.png"  # out: DIR/_plots
        figure.savefig(path, dpi=110)
        plt.close(figure)
        written.append(path)
    return written


def best_and_worst(meta: dict, frame, count: int = 5) -> str:
    """A Markdown table per real metric: the `count` lowest (best) and highest (worst) runs."""
    inputs = [n for n in meta["varied"] + meta["linked"] if n in frame.columns]
    ok = frame[frame["status"].isin(["ok", "warning"])]
    lines = [f"# {meta['name']}: best and worst runs", "",
             f"{len(frame)} runs, {len(frame) - len(ok)} failed."]
    for name, reason in meta.get("absent_metrics", {}).items():
        lines.append(f"Metric `{name}` is absent: {reason}.")
    for metric, info in meta["metrics"].items():
        if metric not in ok.columns or ok[metric].dtype.kind not in "fi":
            continue
        ranked = ok.sort_values(metric)
        header = ["", "run_id"] + inputs + [_metric_label(meta, metric)]
        lines += ["", f"## {metric} ({info['description']}; lowest is best)", "",
                  "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for tag, part in (("best", ranked.head(count)), ("worst", ranked.tail(count)[::-1])):
            for _, row in part.iterrows():
                cells = [tag, row["run_id"]] + [_fmt(row[n]) for n in inputs] + [_fmt(row[metric])]
                lines.append("| " + " | ".join(cells) + " |")
    failed = frame[~frame["status"].isin(["ok", "warning"])]
    if len(failed):
        lines += ["", "## failed runs", "", "| run_id | status | message |", "|---|---|---|"]
        for _, row in failed.head(20).iterrows():
            lines.append(f"| {row['run_id']} | {row['status']} | {str(row['message'])[:200]} |")
    return "\n".join(lines) + "\n"


def _fmt(value) -> str:
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def sensitivity(meta: dict, frame, out: Path) -> list:
    """SALib's Sobol (first-order S1, total ST) or Morris (mu*, sigma) indices per metric, with
    a bar plot and a Markdown table."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    spec = meta["sensitivity"]
    names = list(spec["variables"])
    problem = {"num_vars": len(names), "names": names,
               "bounds": [[v["min"], v["max"]] for v in spec["variables"].values()]}
    method = spec.get("method", "sobol")
    ordered = frame.sort_values("sample_index")
    expected = int(ordered["sample_index"].max()) + 1 if len(ordered) else 0
    metrics = [m for m in meta["metrics"] if meta["metrics"][m]["unit"] != "" and m in frame.columns]
    lines = [f"# {meta['name']}: {method} sensitivity indices", ""]
    results = {}
    for metric in metrics:
        y = ordered[metric].to_numpy(dtype=float)
        if len(y) != expected or not np.all(np.isfinite(y)):
            lines.append(f"`{metric}`: not analysed: {expected - np.sum(np.isfinite(y))} of "
                         f"{expected} runs missing or failed")
            continue
        if method == "sobol":
            from SALib.analyze import sobol

            result = sobol.analyze(problem, y, calc_second_order=False,
                                   seed=int(spec.get("seed", 1)))
            results[metric] = (("S1", result["S1"], result["S1_conf"]),
                               ("ST", result["ST"], result["ST_conf"]))
        else:
            from SALib.analyze import morris

            x = ordered[names].to_numpy(dtype=float)
            result = morris.analyze(problem, x, y, num_levels=int(spec.get("levels", 4)),
                                    seed=int(spec.get("seed", 1)))
            results[metric] = (("mu*", result["mu_star"], result["mu_star_conf"]),
                               ("sigma", result["sigma"], np.zeros(len(names))))
    for name, reason in meta.get("absent_metrics", {}).items():
        lines.append(f"`{name}`: absent: {reason}")
    if not results:
        (out / "sensitivity.md").write_text("\n".join(lines) + "\n")
        return [out / "sensitivity.md"]
    figure, axes = plt.subplots(1, len(results), figsize=(4.5 * len(results) + 1, 4.2),
                                squeeze=False, constrained_layout=True)
    for axis, (metric, indices) in zip(axes[0], results.items()):
        positions = np.arange(len(names))
        width = 0.38
        lines += ["", f"## {_metric_label(meta, metric)}", "",
                  "| variable | " + " | ".join(f"{k} (± conf.)" for k, _, _ in indices) + " |",
                  "|---|" + "---|" * len(indices)]
        for i, name in enumerate(names):
            lines.append(f"| {name} | " + " | ".join(f"{v[i]:.3f} ± {c[i]:.3f}" for _, v, c in indices) + " |")
        for shift, (label, value, conf) in zip((-width / 2, width / 2), indices):
            axis.bar(positions + shift, value, width, yerr=conf, capsize=3, label=label)
        axis.set_xticks(positions, names, rotation=40, ha="right")
        axis.set_title(_metric_label(meta, metric))
        axis.set_ylabel("index" if method == "sobol" else f"elementary effect ({meta['metrics'][metric]['unit']})")
        axis.grid(True, axis="y", alpha=0.3)
        axis.legend()
    figure.suptitle(f"{meta['name']}: {'Sobol first-order and total' if method == 'sobol' else 'Morris'} "
                    f"indices, {len(frame)} runs")
    png = out / "sensitivity.png"
    figure.savefig(png, dpi=110)
    plt.close(figure)
    (out / "sensitivity.md").write_text("\n".join(lines) + "\n")
    return [png, out / "sensitivity.md"]


def plot(results: Path) -> list:
    """Writes the figures and tables into DIR/_plots (which the dataset reader skips)."""
    meta, frame = _load(results)
    out = results / PLOTS
    out.mkdir(exist_ok=True)
    written = []
    if meta.get("sensitivity"):
        written += sensitivity(meta, frame, out)
    else:
        written += heatmaps(meta, frame, out)
    table = best_and_worst(meta, frame)
    (out / "best_worst.md").write_text(table)
    written.append(out / "best_worst.md")
    return written


