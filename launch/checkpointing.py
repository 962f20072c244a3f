"""Atomic checkpoints of a run: the learner's state plus the loop's own state.

A checkpoint is a directory ``ckpt_<iteration>`` holding ``learner.msgpack``
(parameters, optimizer and RNG state, via ``Learner.save``) and ``state.json``.
It is written under a temporary name and renamed into place, so a reader (or a
run restarted after ``kill -9``) sees whole checkpoints or none.
"""

import json
import os
import re
import shutil
import tempfile

from launch.config import write_json_atomically

LEARNER_FILE = "learner.msgpack"
STATE_FILE = "state.json"
_NAME = re.compile(r"^ckpt_(\d{8})$")


class CheckpointManager:
    """Saves, finds and restores the checkpoints in one directory, keeping the newest few."""

    def __init__(self, directory: str, keep: int = 3):
        if keep < 1:
            raise ValueError(f"keep must be at least 1, got {keep}")
        self._directory = directory
        self._keep = keep
        os.makedirs(directory, exist_ok=True)
        for name in os.listdir(directory):  # Leftovers of a save that was killed.
            if name.startswith(".tmp-"):
                shutil.rmtree(os.path.join(directory, name), ignore_errors=True)

    def iterations(self) -> list[int]:
        """Iterations of the complete checkpoints, oldest first."""
        found = []
        for name in os.listdir(self._directory):
            match = _NAME.match(name)
            if match and os.path.exists(os.path.join(self._directory, name, STATE_FILE)):
                found.append(int(match.group(1)))
        return sorted(found)

    def path(self, iteration: int) -> str:
        return os.path.join(self._directory, f"ckpt_{iteration:08d}")

    def save(self, iteration: int, learner, state: dict) -> str:
        """Writes checkpoint ``iteration`` and drops all but the newest ``keep``."""
        final = self.path(iteration)
        if os.path.exists(final):
            shutil.rmtree(final)
        temporary = tempfile.mkdtemp(dir=self._directory, prefix=".tmp-")
        try:
            learner.save(os.path.join(temporary, LEARNER_FILE))
            write_json_atomically(os.path.join(temporary, STATE_FILE),
                                  dict(state, iteration=iteration))
            os.rename(temporary, final)
        except BaseException:
            shutil.rmtree(temporary, ignore_errors=True)
            raise
        _fsync_directory(self._directory)
        for old in self.iterations()[:-self._keep]:
            shutil.rmtree(self.path(old), ignore_errors=True)
        return final

    def latest_state(self) -> dict | None:
        """The newest checkpoint's ``state.json`` (no learner needed), or None."""
        iterations = self.iterations()
        if not iterations:
            return None
        with open(os.path.join(self.path(iterations[-1]), STATE_FILE)) as f:
            return json.load(f)

    def restore_latest(self, learner) -> dict | None:
        """Restores the newest checkpoint into ``learner``; returns its state, or None."""
        state = self.latest_state()
        if state is None:
            return None
        path = self.path(state["iteration"])
        learner.restore(os.path.join(path, LEARNER_FILE))
        if learner.version != state["iteration"]:
            raise ValueError(
                f"checkpoint {path} is inconsistent: learner version {learner.version}, "
                f"iteration {state['iteration']}"
            )
        return state


def _fsync_directory(directory: str):
    fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
