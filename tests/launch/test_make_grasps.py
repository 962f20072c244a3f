"""launch.make_grasps in a subprocess: a worker's shortfall reaches the user as a usage error."""

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_too_few_held_grasps_name_the_flag_and_write_nothing(tmp_path):
    output = tmp_path / "library.npz"
    completed = subprocess.run(
        [sys.executable, "-m", "launch.make_grasps", "--objects=apple,hammer", "--attempts=1",
         "--processes=2", f"--output={output}"],
        cwd=REPO, env=dict(os.environ, PYTHONPATH=str(REPO)), capture_output=True, text=True,
        timeout=300)
    assert completed.returncode == 1, completed.stderr[-3000:]
    assert "apple: only" in completed.stderr and "raise --attempts" in completed.stderr
    assert "Traceback" not in completed.stderr  # A usage error, not the worker's crash.
    assert not output.exists()
