"""Table 1 and Figure 4 (left) of the paper from the runs of a sweep directory.

Table 1: evaluation success rate (``eval.json``), mean ± sample std over seeds,
per object and agent, plus the mean over objects (mean ± std of the per-object
means), as ``table1.md`` and ``table1.csv``. Figure 4 left: training return
(``metrics.csv``) per iteration, mean ± std over seeds, one panel per object and
one line per agent, as ``figure4_left.png``.
"""

import collections
import csv
import json
import os

import numpy as np

from tdrl_suite.experiments import config as config_lib
from tdrl_suite.experiments import metrics, run_experiment

MEAN_ROW = "mean over objects"


def collect_runs(sweep_dir: str) -> list[dict]:
    """task, agent, seed, success_rate, mean_return and return curve of each evaluated run."""
    if not os.path.isdir(sweep_dir):
        raise config_lib.UsageError(f"sweep_dir {sweep_dir!r} is not a directory")
    runs = []
    for name in sorted(os.listdir(sweep_dir)):
        workdir = os.path.join(sweep_dir, name)
        eval_path = os.path.join(workdir, run_experiment.EVAL_FILE)
        if not (os.path.exists(os.path.join(workdir, config_lib.CONFIG_FILE)) and os.path.exists(eval_path)):
            continue
        run_config, _ = config_lib.load_config(workdir)
        with open(eval_path) as f:
            summary = json.load(f)
        rows = metrics.read_metrics(os.path.join(workdir, metrics.METRICS_FILE))
        runs.append({
            "task": run_config.task, "agent": run_config.agent, "seed": run_config.seed,
            "success_rate": summary["success_rate"], "mean_return": summary["mean_return"],
            "returns": np.array([row["episode_return_mean"] for row in rows], float),
        })
    if not runs:
        raise config_lib.UsageError(f"no evaluated runs (config.json and eval.json) under {sweep_dir!r}")
    return runs


def _object(task: str) -> str:
    return task[len("relocate_"):] if task.startswith("relocate_") else task


def _mean_std(values) -> tuple[float, float]:
    values = np.asarray(values, float)
    return float(values.mean()), float(values.std(ddof=1)) if len(values) > 1 else 0.0


def table1(runs: list[dict]) -> tuple[list[str], list[dict]]:
    """(agents, rows): each row has ``object`` and per agent (mean, std, seeds) of success in %."""
    agents = sorted({run["agent"] for run in runs}, key=config_lib.AGENTS.index)
    grouped = collections.defaultdict(list)
    for run in runs:
        if run["success_rate"] is not None:
            grouped[(_object(run["task"]), run["agent"])].append(100.0 * run["success_rate"])
    objects = sorted({obj for obj, _ in grouped})
    rows = []
    for obj in objects:
        row = {"object": obj}
        for agent in agents:
            values = grouped.get((obj, agent))
            row[agent] = (*_mean_std(values), len(values)) if values else None
        rows.append(row)
    mean_row = {"object": MEAN_ROW}
    for agent in agents:
        means = [row[agent][0] for row in rows if row[agent] is not None]
        mean_row[agent] = (*_mean_std(means), len(means)) if means else None
    return agents, rows + [mean_row]


def write_table1(agents, rows, output_dir: str) -> tuple[str, str]:
    """Writes table1.md and table1.csv; returns their paths."""
    def cell(value):
        return "n/a" if value is None else f"{value[0]:.1f} ± {value[1]:.1f}"

    markdown = [
        "Success rate (%) over held-out evaluation episodes, mean ± std over seeds.", "",
        "| object | " + " | ".join(agents) + " |",
        "|---|" + "---|" * len(agents),
    ]
    markdown += [f"| {row['object']} | " + " | ".join(cell(row[a]) for a in agents) + " |" for row in rows]
    md_path = os.path.join(output_dir, "table1.md")
    with open(md_path, "w") as f:
        f.write("\n".join(markdown) + "\n")
    csv_path = os.path.join(output_dir, "table1.csv")
    with open(csv_path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["object", "agent", "success_mean", "success_std", "num"])
        for row in rows:
            for agent in agents:
                if row[agent] is not None:
                    writer.writerow([row["object"], agent, *row[agent]])
    return md_path, csv_path


def plot_return_curves(runs: list[dict], path: str):
    """Figure 4 left: training return per iteration, mean ± std over seeds, a panel per object."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    objects = sorted({_object(run["task"]) for run in runs})
    columns = min(3, len(objects))
    rows = -(-len(objects) // columns)
    figure, axes = plt.subplots(rows, columns, figsize=(4 * columns, 3 * rows), squeeze=False)
    for ax, obj in zip(axes.flat, objects):
        for agent in sorted({run["agent"] for run in runs}, key=config_lib.AGENTS.index):
            curves = [run["returns"] for run in runs if _object(run["task"]) == obj and run["agent"] == agent]
            if not curves:
                continue
            length = min(len(curve) for curve in curves)  # Seeds may be at different iterations.
            stacked = np.stack([curve[:length] for curve in curves])
            mean, std = stacked.mean(axis=0), stacked.std(axis=0)
            iterations = np.arange(1, length + 1)
            ax.plot(iterations, mean, marker="o" if length < 20 else None,
                    label=f"{agent} ({len(curves)} seed{'s' if len(curves) > 1 else ''})")
            ax.fill_between(iterations, mean - std, mean + std, alpha=0.25)
        ax.set_title(obj)
        ax.set_xlabel("iteration")
        ax.set_ylabel("training return")
        ax.legend(fontsize="small")
    for ax in list(axes.flat)[len(objects):]:
        ax.set_visible(False)
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)
