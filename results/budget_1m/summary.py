"""Would a 1 M-step budget do what 2 M steps do? (issue 11 item 4's wall-clock)

Part 1, from the headline table's 18 runs (2 M steps, `results/runs/<object>_lib2_2m_s<seed>/`):
the training loop's wall-clock when the run had spent 1 M steps (iteration 41: 787,200
on-policy steps + 200,000 demonstration steps) against its end, and the deterministic
policy's 10-episode evaluation at iteration 40 against the last one.
Part 2: runs trained to 1 M steps (`--env_steps=1000000`, 41 iterations) beside the
table's run of the same object and seed, both on the two held-out sets of 100 episodes.
usage (repository root): python results/budget_1m/summary.py
"""
import csv
import json
import os

OBJECTS = ("apple", "banana", "light_bulb", "camera", "hammer", "bottle")
RUNS = "results/runs"
# 1 M-step runs: (object, seed, run, eval file on set 0, on set 1, and where the run was
# resumed to 2 M steps, its 2 M eval files on set 0 and set 1). Session 31 resumed four of
# them to 1.5 M steps and renamed their 1 M files eval_1m*.json (results/budget_1p5m/).
ONE_MILLION = (
    ("bottle", 0, "bottle_lowsite_s0", "eval_1m.json", "eval_1m_seed1.json", "eval.json", "eval_seed1.json"),
    ("banana", 1, "banana_1m_s1", "eval_1m.json", "eval_1m_seed1.json"),
    ("hammer", 2, "hammer_1m_s2", "eval_1m.json", "eval_1m_seed1.json"),
    ("camera", 2, "camera_1m_s2", "eval.json", "eval_seed1.json", "eval_2m.json", "eval_2m_seed1.json"),
    ("light_bulb", 0, "light_bulb_1m_s0", "eval_1m.json", "eval_1m_seed1.json"),
    ("apple", 0, "apple_1m_s0", "eval_1m.json", "eval_1m_seed1.json"),
)


def rows(run):
    with open(os.path.join(RUNS, run, "metrics.csv")) as file:
        return {int(r["iteration"]): r for r in csv.DictReader(file)}


def success(run, name):
    path = os.path.join(RUNS, run, name)
    return json.load(open(path))["success_rate"] if os.path.exists(path) else None


print("Part 1: the table's 2 M-step runs")
print(f"{'run':22s} {'loop s @1M':>10s} {'loop s end':>10s} {'eval10 @it40':>12s} {'eval10 end':>10s}")
for name in OBJECTS:
    for seed in range(3):
        run = f"{name}_lib2_2m_s{seed}"
        metrics = rows(run)
        last = max(metrics)
        print(f"{run:22s} {float(metrics[41]['wall_seconds']):10.0f} {float(metrics[last]['wall_seconds']):10.0f}"
              f" {metrics[40]['eval_success_rate']:>12s} {metrics[last]['eval_success_rate'] or metrics[last - 3]['eval_success_rate']:>10s}")

print("\nPart 2: trained to 1 M steps, against the table's 2 M-step run of the same object and seed")
print(f"{'run':22s} {'1 M: set 0 / 1':>16s} {'2 M (table): set 0 / 1':>24s}")
for name, seed, run, set0, set1, *resumed in ONE_MILLION:
    if not os.path.exists(os.path.join(RUNS, run)):
        continue
    table = f"{name}_lib2_2m_s{seed}"
    line = (f"{run:22s} {success(run, set0)!s:>7s} / {success(run, set1)!s:<6s}"
            f" {success(table, 'eval.json')!s:>13s} / {success(table, 'eval_seed1.json')!s:<6s}")
    if resumed:  # Resumed to 2 M steps in the same workdir: its own 2 M figures too.
        line += f"   this run at 2 M: {success(run, resumed[0])} / {success(run, resumed[1])}"
    print(line)
