"""Atomic checkpoints of a run: the learner's state plus the loop's own state.

A checkpoint is a directory ``ckpt_<iteration>`` holding ``learner.msgpack``
(parameters, optimizer and RNG state, via ``Learner.save``) and ``state.json``.
It is written under a temporary name and renamed into place, so a reader (or a
run restarted after ``kill -9``) sees whole checkpoints or none. A checkpoint that
was damaged afterwards (a truncated or foreign file) is skipped with a warning:
restoring falls back to the newest one that validates.
"""

import json
import os
import re
import shutil
import tempfile

from absl import logging

from tdrl_suite.experiments.config import write_json_atomically

LEARNER_FILE = "learner.msgpack"
STATE_FILE = "state.json"
_NAME = re.compile(r"^ckpt_(\d{8})$")


class CheckpointError(ValueError):
    """A directory holds checkpoints, but none of them validates."""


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
        """The ``state.json`` of the newest checkpoint whose state reads (no learner needed), or None."""
        for iteration in reversed(self.iterations()):
            try:
                return self._read_state(iteration)
            except ValueError as error:
                logging.warning("skipping checkpoint %s: %s", self.path(iteration), error)
        return None

    def restore_latest(self, learner) -> dict | None:
        """Restores the newest checkpoint that validates into ``learner``; returns its state.

        None when there is no checkpoint; ``CheckpointError`` naming every file that
        failed when there are checkpoints but none validates.
        """
        failures = []
        for iteration in reversed(self.iterations()):
            path = os.path.join(self.path(iteration), LEARNER_FILE)
            try:
                state = self._read_state(iteration)
                learner.restore(path)
                if learner.version != state["iteration"]:
                    raise ValueError(f"inconsistent: learner version {learner.version}, "
                                     f"iteration {state['iteration']}")
                return state
            except (OSError, ValueError) as error:
                logging.warning("skipping checkpoint %s: %s", path, error)
                failures.append(f"{path} ({error})")
        if failures:
            raise CheckpointError(f"no checkpoint in {self._directory} validates: " + "; ".join(failures))
        return None

    def _read_state(self, iteration: int) -> dict:
        path = os.path.join(self.path(iteration), STATE_FILE)
        try:
            with open(path) as f:
                state = json.load(f)
        except (OSError, ValueError) as error:
            raise ValueError(f"{path} does not read as JSON: {error}") from error
        if not isinstance(state, dict) or state.get("iteration") != iteration:
            raise ValueError(f"{path} does not hold iteration {iteration}")
        return state


def _fsync_directory(directory: str):
    fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
