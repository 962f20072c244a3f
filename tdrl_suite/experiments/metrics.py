"""Per-iteration metrics: a CSV file, TensorBoard event files and the log line.

On a resume, rows after the restored checkpoint's iteration (written by the run
that was interrupted) are dropped from the CSV and purged from TensorBoard, so
each iteration appears once.
"""

import csv
import math
import os

from tdrl_suite import atomic

METRICS_FILE = "metrics.csv"
TENSORBOARD_DIR = "tensorboard"
COLUMNS = (
    "iteration", "total_steps", "episode_return_mean", "success_rate", "lifted_rate",
    "mean_max_lift", "eval_success_rate", "eval_return_mean",
    "kl", "policy_accepted", "step_fraction", "value_loss_after", "value_explained_variance",
    "log_std_mean", "sampling_seconds",
    "update_seconds", "steps_per_second", "wall_seconds",
)


def read_metrics(path: str) -> list[dict]:
    """The CSV's rows with numbers parsed (empty cells become None)."""
    with open(path, newline="") as f:
        return [{key: _number(value) for key, value in row.items()} for row in csv.DictReader(f)]


def _number(text: str):
    return None if text == "" else float(text)


class MetricsWriter:
    """Appends one row per iteration to ``metrics.csv`` and to TensorBoard."""

    def __init__(self, workdir: str, resume_iteration: int = 0):
        self._path = os.path.join(workdir, METRICS_FILE)
        if os.path.exists(self._path):
            self._truncate(resume_iteration)
        new = not os.path.exists(self._path)
        self._file = open(self._path, "a", newline="")
        self._writer = csv.DictWriter(self._file, COLUMNS)
        if new:
            self._writer.writeheader()
            self._file.flush()
        # Imported here: it takes about as long as the rest of run_experiment's imports,
        # and the commands that only read runs (evaluate, report, ship) never write metrics.
        from tensorboardX import SummaryWriter

        self._tensorboard = SummaryWriter(
            os.path.join(workdir, TENSORBOARD_DIR), purge_step=resume_iteration + 1
        )

    def _truncate(self, resume_iteration: int):
        rows = [row for row in read_metrics(self._path) if row["iteration"] <= resume_iteration]
        with atomic.atomic_open(self._path, "w", newline="") as f:
            writer = csv.DictWriter(f, COLUMNS)
            writer.writeheader()
            writer.writerows({k: _cell(row.get(k)) for k in COLUMNS} for row in rows)

    def write(self, row: dict):
        """Writes the ``COLUMNS`` of ``row`` to the CSV, and all its numbers to TensorBoard."""
        self._writer.writerow({key: _cell(row.get(key)) for key in COLUMNS})
        self._file.flush()
        os.fsync(self._file.fileno())
        for key, value in row.items():
            if key != "iteration" and isinstance(value, (int, float)):
                self._tensorboard.add_scalar(key, float(value), int(row["iteration"]))
        self._tensorboard.flush()

    def close(self):
        self._file.close()
        self._tensorboard.close()


def _cell(value):
    if value is None:
        return ""
    if isinstance(value, bool):
        return int(value)
    if isinstance(value, float) and value.is_integer() and abs(value) < 2**53:
        return int(value)
    return value


def format_log_line(row: dict, num_iterations: int, eta_seconds: float) -> str:
    """One line per iteration: progress, success (training episodes, and the latest
    evaluation's), return, KL, time split, speed, ETA."""
    def percent(key):
        value = row.get(key)
        return "   -  " if value is None else f"{100 * value:5.1f}%"

    return (
        f"iter {int(row['iteration']):>{len(str(num_iterations))}d}/{num_iterations} "
        f"success {percent('success_rate')} eval {percent('eval_success_rate')} "
        f"return {row['episode_return_mean']:9.2f} "
        f"kl {row['kl']:.4f} sample {row['sampling_seconds']:6.2f}s "
        f"learn {row['update_seconds']:5.2f}s {row['steps_per_second']:7.0f} steps/s "
        f"eta {_duration(eta_seconds)}"
    )


def _duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    seconds = int(round(seconds))
    hours, rest = divmod(seconds, 3600)
    return f"{hours}:{rest // 60:02d}:{rest % 60:02d}"
