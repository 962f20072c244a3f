"""Summary of session 16's rollout-layout trainings: final deterministic return per seed."""
import glob
import json
import os

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
BENCH = os.path.dirname(os.path.dirname(HERE))  # results/bench_learning


def seed_of(path):
    """The seed in a file name such as walker-walk_3_r2000.json or trpo_walker-walk_3.json."""
    return next(int(part) for part in os.path.basename(path)[:-len('.json')].split('_') if part.isdigit())


def row(task, label, files):
    values = [json.load(open(path))['final_return'] for path in files]
    return (f"{task} | {label} | seeds {[seed_of(p) for p in files]} | "
            + " / ".join(f"{v:.0f}" for v in values)
            + f" | mean {np.mean(values):.0f} ± {np.std(values, ddof=1) / np.sqrt(len(values)):.0f} (s.e.)")


for task in ('walker-walk', 'cheetah-run'):
    for label, pattern in (('NPG (DMC_NPG), whole episodes, 2 per update (rollout 2000)', f'npg/{task}_*_r2000.json'),
                           ('NPG (DMC_NPG), 2048-step rollouts across episode ends', f'npg/{task}_*_r2048.json'),
                           ('sb3-contrib TRPO, n_steps 2000 (whole episodes)', f'trpo_n_steps_2000/{task}_*.json')):
        files = sorted(glob.glob(os.path.join(HERE, pattern)), key=seed_of)
        if files:
            print(row(task, label, files))
# TRPO's defaults (n_steps 2048): the bench's seeds 0-2 and the later seeds' diagnostics.
trpo_defaults = {
    'walker-walk': [f'{BENCH}/trpo/walker-walk_{s}.json' for s in range(3)]
    + [f'{BENCH}/diagnostics/session14_npg_variants/seed3/trpo_walker-walk_3.json',
       f'{BENCH}/diagnostics/session15_npg_variants/bench_seed3/trpo_walker-walk_4.json'],
    'cheetah-run': [f'{BENCH}/trpo/cheetah-run_{s}.json' for s in range(3)]
    + [f'{BENCH}/diagnostics/session15_npg_variants/bench_seed3/trpo_cheetah-run_3.json']}
for task, files in trpo_defaults.items():
    print(row(task, 'sb3-contrib TRPO, defaults (n_steps 2048)', files))
