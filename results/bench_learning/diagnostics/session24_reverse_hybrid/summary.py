"""Prints cheetah-run's final deterministic returns of the reverse hybrid (sb3's TRPO learner on
this repository's collection) beside TRPO's defaults and the closest copy on 2,048-step
rollouts, over the seeds run so far (run from anywhere: paths are relative to this file)."""

import glob
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "session22_cheetah_seeds10_19"))
import summary as session22  # noqa: E402  (its file patterns and loaders)

from bench.learning import mean_and_standard_error, trpo_curve  # noqa: E402  (path set above)


def main():
    hybrid = {int(os.path.basename(p)[len("cheetah-run_"):-len(".json")]): trpo_curve(p)[-1][1]
              for p in glob.glob(os.path.join(HERE, "cheetah-run_*.json"))}
    seeds = sorted(hybrid)
    if not seeds:
        raise SystemExit(f"no cheetah-run_<seed>.json in {HERE}")
    learners = {
        "TRPO, defaults (sb3's collection)": (trpo_curve, session22.TRPO),
        "closest copy, 2,048-step rollouts": (trpo_curve, session22.CLOSEST_COPY_2048),
        "DMC_NPG": (session22.npg_curve, session22.DMC_NPG),
    }
    print(f"cheetah-run, 300 k steps, seeds {', '.join(map(str, seeds))} ({len(seeds)})")
    rows = {"sb3's TRPO on this repository's collection": [hybrid[s] for s in seeds]}
    for name, (load, patterns) in learners.items():
        rows[name] = [load(session22.find(patterns, s))[-1][1] for s in seeds]
    reference = rows["TRPO, defaults (sb3's collection)"]
    for name, values in rows.items():
        mean, error = mean_and_standard_error(values)
        differences = [v - r for v, r in zip(values, reference)]
        difference, difference_error = mean_and_standard_error(differences)
        print(f"  {name:44s} {mean:6.1f} ± {error:4.1f}; paired difference to TRPO "
              f"{difference:6.1f} ± {difference_error:4.1f}; {' / '.join(f'{v:.0f}' for v in values)}")


if __name__ == "__main__":
    main()
