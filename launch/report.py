"""Table 1 and Figure 4 of the paper, and the time to 90 % success, from a sweep directory.

    python -m launch.report --sweep_dir=runs/sweep

Writes ``table1.md``, ``table1.csv``, ``figure4.png`` and ``time_to_90.md`` (see
``tdrl_suite.experiments.reporting``) and prints the table.
"""

import os
import sys

from absl import app, flags

from tdrl_suite.experiments import config as config_lib
from tdrl_suite.experiments import reporting

_SWEEP_DIR = flags.DEFINE_string("sweep_dir", os.path.join("runs", "sweep"), "A launch.sweep directory.")
_OUTPUT_DIR = flags.DEFINE_string("output_dir", None, "Where to write the report (default: sweep_dir).")


def main(argv):
    if len(argv) > 1:
        sys.exit(f"launch.report: error: unexpected arguments {argv[1:]}")
    try:
        runs = reporting.collect_runs(_SWEEP_DIR.value)
    except config_lib.UsageError as error:
        print(f"launch.report: error: {error}", file=sys.stderr)
        sys.exit(2)
    output_dir = _OUTPUT_DIR.value or _SWEEP_DIR.value
    os.makedirs(output_dir, exist_ok=True)
    md_path, csv_path = reporting.write_table1(*reporting.table1(runs), output_dir, runs)
    figure_path = os.path.join(output_dir, "figure4.png")
    reporting.plot_success_curves(runs, figure_path)
    time_path = reporting.write_time_to_90(reporting.time_to_90(runs), output_dir)
    with open(md_path) as f:
        print(f.read(), end="")
    print(f"wrote {md_path}, {csv_path}, {figure_path} and {time_path} from {len(runs)} runs")


if __name__ == "__main__":
    app.run(main)
