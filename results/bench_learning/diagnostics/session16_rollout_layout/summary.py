"""Summary of session 16's rollout-layout trainings: final deterministic return per seed."""
import glob, json, os, numpy as np
D = os.path.dirname(os.path.abspath(__file__))
def final(path): return json.load(open(path))['final_return']
out = []
for task in ('walker-walk', 'cheetah-run'):
    for label, pattern in (('NPG (DMC_NPG), whole episodes, 2 per update (rollout 2000)', f'{D}/npg/{task}_*_r2000.json'),
                           ('NPG (DMC_NPG), 2048-step rollouts across episode ends', f'{D}/npg/{task}_*_r2048.json'),
                           ('sb3-contrib TRPO, n_steps 2000 (whole episodes)', f'{D}/trpo_n_steps_2000/{task}_*.json')):
        files = sorted(glob.glob(pattern), key=lambda p: int(os.path.basename(p).split('_')[1].split('.')[0]))
        seeds = [int(os.path.basename(p).split('_')[1].split('.')[0]) for p in files]
        vals = [final(p) for p in files]
        if vals:
            out.append(f"{task} | {label} | seeds {seeds} | " + " / ".join(f"{v:.0f}" for v in vals)
                       + f" | mean {np.mean(vals):.0f} ± {np.std(vals, ddof=1) / np.sqrt(len(vals)):.0f} (s.e.)")
print("\n".join(out))
R = os.path.dirname(os.path.dirname(D))
trpo2048 = {
    'walker-walk': [f'{R}/trpo/walker-walk_{s}.json' for s in range(3)]
    + [f'{R}/diagnostics/session14_npg_variants/seed3/trpo_walker-walk_3.json',
       f'{R}/diagnostics/session15_npg_variants/bench_seed3/trpo_walker-walk_4.json'],
    'cheetah-run': [f'{R}/trpo/cheetah-run_{s}.json' for s in range(3)]
    + [f'{R}/diagnostics/session15_npg_variants/bench_seed3/trpo_cheetah-run_3.json']}
for task, files in trpo2048.items():
    vals = [final(p) for p in files]
    print(f"{task} | sb3-contrib TRPO, defaults (n_steps 2048) | seeds {list(range(len(vals)))} | "
          + " / ".join(f"{v:.0f}" for v in vals) + f" | mean {np.mean(vals):.0f} ± {np.std(vals, ddof=1) / np.sqrt(len(vals)):.0f} (s.e.)")
