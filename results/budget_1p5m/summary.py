"""One recipe at 1 M, 1.5 M and 2 M steps (issue 11 item 4's wall-clock target).

For each run that stopped at a budget, or was resumed in its own workdir through several
(`results/runs/<run>/eval_<budget>.json` and `eval_<budget>_seed1.json`, the two held-out
sets of 100 episodes; a run's `eval.json` / `eval_seed1.json` are its last budget's), the
success rate at each budget, beside the headline table's 2 M-step run of the same object
and seed (older prior, same recipe). Then the mean over the runs at 1.5 M steps, per object, and the wall-clock of the fresh
1.5 M-step runs (their `RUN.txt`, which says how many actors ran and what ran beside them).
usage (repository root): python results/budget_1p5m/summary.py
"""
import json
import os
import re

RUNS = "results/runs"
# (object, seed, run, {budget: stem}): the budget's evaluations are <stem>.json (set 0)
# and <stem>_seed1.json (set 1).
RUNS_BY_BUDGET = (
    ("apple", 0, "apple_1m_s0", {"1M": "eval_1m", "1.5M": "eval"}),
    ("banana", 1, "banana_1m_s1", {"1M": "eval_1m", "1.5M": "eval"}),
    ("light_bulb", 0, "light_bulb_1m_s0", {"1M": "eval_1m", "1.5M": "eval"}),
    ("hammer", 2, "hammer_1m_s2", {"1M": "eval_1m", "1.5M": "eval"}),
    ("camera", 2, "camera_1m_s2", {"1M": "eval", "2M": "eval_2m"}),
    ("bottle", 0, "bottle_lowsite_s0", {"1M": "eval_1m", "2M": "eval"}),
    ("camera", 0, "camera_1p5m_s0", {"1.5M": "eval"}),
    ("hammer", 0, "hammer_1p5m_s0", {"1.5M": "eval"}),
    ("bottle", 0, "bottle_1p5m_s0", {"1.5M": "eval"}),
    ("hammer", 1, "hammer_1p5m_s1", {"1.5M": "eval"}),
    ("camera", 1, "camera_1p5m_s1", {"1.5M": "eval"}),
    ("bottle", 1, "bottle_1p5m_s1", {"1.5M": "eval"}),
    ("banana", 0, "banana_1p5m_s0", {"1.5M": "eval"}),
    ("camera", 2, "camera_1p5m_s2", {"1.5M": "eval"}),
    ("bottle", 2, "bottle_1p5m_s2", {"1.5M": "eval"}),
    ("banana", 2, "banana_1p5m_s2", {"1.5M": "eval"}),
    ("light_bulb", 1, "light_bulb_1p5m_s1", {"1.5M": "eval"}),
    ("light_bulb", 2, "light_bulb_1p5m_s2", {"1.5M": "eval"}),
    ("apple", 1, "apple_1p5m_s1", {"1.5M": "eval"}),
    ("apple", 2, "apple_1p5m_s2", {"1.5M": "eval"}),
)
BUDGETS = ("1M", "1.5M", "2M")


def success(run, name):
    path = os.path.join(RUNS, run, name)
    return json.load(open(path))["success_rate"] if os.path.exists(path) else None


def pair(run, stem):
    """The success rates on sets 0 and 1 from ``<stem>.json`` and ``<stem>_seed1.json``."""
    rates = [success(run, f"{stem}{suffix}.json") for suffix in ("", "_seed1")]
    return None if None in rates else rates


print(f"{'run':20s} " + " ".join(f"{b + ': set 0 / 1':>16s}" for b in BUDGETS)
      + f" {'table 2 M: set 0 / 1':>22s}")
at_1p5m = {}
for name, seed, run, budgets in RUNS_BY_BUDGET:
    if not os.path.exists(os.path.join(RUNS, run)):
        continue
    cells = []
    for budget in BUDGETS:
        rates = pair(run, budgets[budget]) if budget in budgets else None
        cells.append(f"{rates[0]:7.2f} / {rates[1]:<6.2f}" if rates else f"{'':7s}   {'':6s}")
        if budget == "1.5M" and rates:
            at_1p5m.setdefault(name, []).append((seed, sum(rates) / 2))
    table = pair(f"{name}_lib2_2m_s{seed}", "eval")
    print(f"{run:20s} " + " ".join(cells) + f" {table[0]:12.2f} / {table[1]:<6.2f}")

print("\nAt 1.5 M steps, per object: seeds, mean of the two sets per seed, mean over seeds")
for name, entries in at_1p5m.items():
    seeds = ", ".join(f"s{seed} {rate:.3f}" for seed, rate in sorted(entries))
    print(f"{name:12s} {seeds:40s} mean {sum(r for _, r in entries) / len(entries):.3f}")

print("\nWall-clock of the fresh 1.5 M-step runs (launch.run, start to exit; RUN.txt says how many actors and what ran beside)")
for name, seed, run, budgets in RUNS_BY_BUDGET:
    path = os.path.join(RUNS, run, "RUN.txt")
    found = re.search(r"^wall: (\d+) s", open(path).read(), re.M) if os.path.exists(path) else None
    if found:
        print(f"{run:20s} {int(found.group(1)):5d} s ({int(found.group(1)) / 60:.1f} min)")
