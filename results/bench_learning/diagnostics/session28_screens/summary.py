"""Prints session 28's screens against `DMC_NPG` (`../session26_critic/`) and sb3-contrib
TRPO's defaults on the same seeds, as session 27's `summary.py` prints its own.

Screens (directories beside this file, each with `npg/<task>_<seed>/`): `step04`,
`--config.normalized_step_size=0.04` on walker-walk (session 27 ran it on cheetah-run);
`orthogonal`, `--config.weight_init=orthogonal` (sb3-contrib's initialisation).
Usage: python summary.py (run from anywhere)."""

import importlib.util
import os

HERE = os.path.dirname(os.path.abspath(__file__))
# Loaded under its own name: it imports session 26's `summary` module itself.
_SPEC = importlib.util.spec_from_file_location(
    "session27_summary", os.path.join(os.path.dirname(HERE), "session27_screens", "summary.py"))
session27_summary = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(session27_summary)

if __name__ == "__main__":
    session27_summary.main(HERE)
