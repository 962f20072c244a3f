"""Table 1, Figure 4 and the time to 90 % success from the runs of a sweep directory.

Table 1: evaluation success rate (``eval.json``), mean ± sample std over seeds,
per object and agent, plus the mean over objects (mean ± std of the per-object
means), as ``table1.md`` and ``table1.csv``. Figure 4: the stochastic policy's
training success per iteration (``metrics.csv``) against environment steps,
demonstration recording included, mean ± std over seeds, one panel per object and one
line per agent, the clone's evaluation where there is one and the final evaluation
marked, as ``figure4.png``. ``time_to_90.md``: the environment steps and wall-clock
until the training success first reaches 90 %, per run.
"""

import collections
import csv
import json
import os

import numpy as np

from tdrl_suite import atomic
from tdrl_suite.experiments import config as config_lib
from tdrl_suite.experiments import metrics, run_experiment

MEAN_ROW = "mean over objects"
# The paper's Table 1 (success %, after ~1e9 simulator steps per policy), beside ours.
PAPER_TABLE1 = {
    "paper T-DRL": {"apple": 94.7, "banana": 92.6, "hammer": 94.4, "light_bulb": 87.6,
                    "bottle": 90.4, "camera": 81.2, MEAN_ROW: 90.1},
    "paper NPG": {"apple": 91.6, "banana": 88.4, "hammer": 89.0, "light_bulb": 68.5,
                  "bottle": 21.8, "camera": 32.4, MEAN_ROW: 65.3},
}


def collect_runs(sweep_dir: str) -> list[dict]:
    """Each evaluated run in ``sweep_dir``: its name (a linked run's own directory name),
    task, agent (its variant, ``ExperimentConfig.variant``), seed, final evaluation, the
    clone's evaluation and its training curve."""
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
        trained = [row for row in rows if row["iteration"] >= 1]
        clone = [row["eval_success_rate"] for row in rows if row["iteration"] == 0]
        # The demonstrations' environment steps count towards the budget.
        demonstration_steps = run_config.npg.num_demonstrations * run_config.horizon
        runs.append({
            "name": os.path.basename(os.path.realpath(workdir)), "task": run_config.task,
            "agent": run_config.variant(),
            "seed": run_config.seed, "success_rate": summary["success_rate"],
            "eval_episodes": summary["episodes"], "mean_return": summary["mean_return"],
            "demonstration_steps": demonstration_steps,
            "clone_success": clone[0] if clone else None,
            "steps": np.array([demonstration_steps + row["total_steps"] for row in trained], float),
            "training_success": np.array([row["success_rate"] for row in trained], float),
            "wall_seconds": np.array([row["wall_seconds"] for row in trained], float),
        })
    if not runs:
        raise config_lib.UsageError(f"no evaluated runs (config.json and eval.json) under {sweep_dir!r}")
    return runs


def _object(task: str) -> str:
    return task[len("relocate_"):] if task.startswith("relocate_") else task


def _variant_order(name: str):
    """``config.VARIANTS``' order, other variants after them by name."""
    names = list(config_lib.VARIANTS)
    return (names.index(name) if name in names else len(names), name)


def _agents(runs):
    return sorted({run["agent"] for run in runs}, key=_variant_order)


def _mean_std(values) -> tuple[float, float]:
    values = np.asarray(values, float)
    return float(values.mean()), float(values.std(ddof=1)) if len(values) > 1 else 0.0


def table1(runs: list[dict]) -> tuple[list[str], list[dict]]:
    """(agents, rows): each row has ``object`` and per agent (mean, std, seeds) of success in %;
    the last, ``MEAN_ROW``, (mean, std, objects) over the objects, None for an agent without
    runs on every object."""
    agents = _agents(runs)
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
    # Over every object or none: a mean over the objects an agent happens to have would
    # not compare with a full column's.
    mean_row = {"object": MEAN_ROW}
    for agent in agents:
        means = [row[agent][0] for row in rows if row[agent] is not None]
        mean_row[agent] = (*_mean_std(means), len(means)) if len(means) == len(rows) else None
    return agents, rows + [mean_row]


def _span(values) -> str:
    values = sorted(set(values))
    return f"{values[0]:,}" if len(values) == 1 else f"{values[0]:,}–{values[-1]:,}"


def _budget(agents, runs) -> str:
    """The environment steps per run: one span, or where the agents' spans differ, each span
    with the agents that ran it, so that a column trained for less does not hide in a range."""
    by_span = {}
    for agent in agents:
        steps = [int(run["steps"][-1]) for run in runs if run["agent"] == agent and len(run["steps"])]
        if steps:
            by_span.setdefault(_span(steps), []).append(agent)
    if len(by_span) == 1:
        return next(iter(by_span))
    return "; ".join(f"{span} ({', '.join(names)})" for span, names in by_span.items())


def write_table1(agents, rows, output_dir: str, runs: list[dict] | None = None) -> tuple[str, str]:
    """Writes table1.md (with the paper's figures beside ours, and the budget and
    evaluation protocol of ``runs`` when given) and table1.csv; returns their paths."""
    def cell(value):
        return "n/a" if value is None else f"{value[0]:.1f} ± {value[1]:.1f} ({value[2]})"

    markdown = ["Success rate (%) of the deterministic policy over held-out evaluation episodes, "
                "mean ± std over training seeds (their number in brackets; the mean row: over objects, "
                "for the agents with runs on every object)."]
    if runs:
        markdown.append(
            f"Budget: {_budget(agents, runs)} environment steps per run, demonstrations included; "
            f"{_span(run['eval_episodes'] for run in runs)} evaluation episodes per run. "
            "The paper's columns: its Table 1, after ~1e9 steps per policy.")
    columns = [*agents, *PAPER_TABLE1]
    markdown += [
        "",
        "| object | " + " | ".join(columns) + " |",
        "|---|" + "---|" * len(columns),
    ]
    for row in rows:
        ours = [cell(row[a]) for a in agents]
        paper = [f"{table[row['object']]:.1f}" if row["object"] in table else "" for table in PAPER_TABLE1.values()]
        markdown.append(f"| {row['object']} | " + " | ".join(ours + paper) + " |")
    md_path = os.path.join(output_dir, "table1.md")
    with atomic.atomic_open(md_path, "w") as f:
        f.write("\n".join(markdown) + "\n")
    csv_path = os.path.join(output_dir, "table1.csv")
    with atomic.atomic_open(csv_path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["object", "agent", "success_mean", "success_std", "num"])
        for row in rows:
            for agent in agents:
                if row[agent] is not None:
                    writer.writerow([row["object"], agent, *row[agent]])
    return md_path, csv_path


def agent_colours(runs: list[dict]) -> dict:
    """One matplotlib colour per agent, the same in every panel whichever objects it ran on."""
    return {agent: f"C{index % 10}" for index, agent in enumerate(_agents(runs))}


def plot_success_curves(runs: list[dict], path: str):
    """Figure 4: training success against environment steps, mean ± std over seeds,
    a panel per object; circles mark the clones' evaluations, squares the final ones."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    objects = sorted({_object(run["task"]) for run in runs})
    columns = min(3, len(objects))
    rows = -(-len(objects) // columns)
    figure, axes = plt.subplots(rows, columns, figsize=(4.5 * columns, 3.3 * rows), squeeze=False)
    colours = agent_colours(runs)
    for ax, obj in zip(axes.flat, objects):
        for agent in _agents(runs):
            group = [run for run in runs if _object(run["task"]) == obj and run["agent"] == agent]
            if not group:
                continue
            length = min(len(run["steps"]) for run in group)  # Seeds may be at different iterations.
            steps = group[0]["steps"][:length] / 1e6
            stacked = 100 * np.stack([run["training_success"][:length] for run in group])
            mean, std = stacked.mean(axis=0), stacked.std(axis=0)
            line, = ax.plot(steps, mean, marker="o" if length < 20 else None, color=colours[agent],
                            label=f"{agent} ({len(group)} seed{'s' if len(group) > 1 else ''})")
            ax.fill_between(steps, mean - std, mean + std, color=line.get_color(), alpha=0.2)
            clones = [run["clone_success"] for run in group if run["clone_success"] is not None]
            if clones:
                ax.plot([group[0]["demonstration_steps"] / 1e6], [100 * np.mean(clones)], "o",
                        color=line.get_color(), markerfacecolor="none")
            final = 100 * np.array([run["success_rate"] for run in group])
            ax.errorbar([group[0]["steps"][-1] / 1e6], [final.mean()], yerr=[final.std()], fmt="s",
                        color=line.get_color(), capsize=3)
        ax.set_title(obj)
        ax.set_xlabel("million environment steps (demonstrations included)")
        ax.set_xlim(left=0)
        ax.set_ylabel("success (%)")
        ax.set_ylim(-2, 102)
        # Curves sit near 100 % (with demonstrations) or near 0 % (from scratch).
        ax.legend(fontsize="small", loc="center right")
    for ax in list(axes.flat)[len(objects):]:
        ax.set_visible(False)
    figure.tight_layout()
    with atomic.atomic_path(path, suffix=".png") as temporary:
        figure.savefig(temporary, dpi=100)
    plt.close(figure)


def time_to_90(runs: list[dict], threshold: float = 0.9) -> list[dict]:
    """Per run: environment steps and wall seconds at the first iteration whose training
    success reaches ``threshold`` (None if none does), and the run's steps in all."""
    table = []
    for run in sorted(runs, key=lambda r: (_object(r["task"]), _variant_order(r["agent"]), r["seed"])):
        reached = np.flatnonzero(run["training_success"] >= threshold)
        first = int(reached[0]) if reached.size else None
        table.append({
            "object": _object(run["task"]), "agent": run["agent"], "seed": run["seed"], "run": run["name"],
            "steps": None if first is None else int(run["steps"][first]),
            "wall_seconds": None if first is None else float(run["wall_seconds"][first]),
            "total_steps": int(run["steps"][-1]) if len(run["steps"]) else 0,
        })
    return table


def write_time_to_90(table: list[dict], output_dir: str) -> str:
    """Writes time_to_90.md; returns its path."""
    lines = [
        "Environment steps (demonstration recording included) and wall-clock until the stochastic",
        "policy's training success over one iteration's episodes first reaches 90 %. The wall-clock",
        "is the training loop's (`metrics.csv`), without recording and cloning the demonstrations.",
        "", "| object | agent | seed | run | steps to 90 % | wall to 90 % | steps in all |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in table:
        steps = "not reached" if row["steps"] is None else f"{row['steps']:,}"
        wall = "" if row["wall_seconds"] is None else f"{row['wall_seconds'] / 60:.1f} min"
        lines.append(f"| {row['object']} | {row['agent']} | {row['seed']} | {row['run']} | {steps} | "
                     f"{wall} | {row['total_steps']:,} |")
    path = os.path.join(output_dir, "time_to_90.md")
    with atomic.atomic_open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    return path
