"""N actor processes on one machine: parameters broadcast, trajectories returned.

Processes start with ``spawn`` or ``forkserver`` (JAX is not fork-safe). Each
worker holds at most one episode; a worker that dies has its episode re-run by
another and is replaced, so the iteration completes.
"""

import collections
import multiprocessing
import traceback
from multiprocessing import connection

from absl import logging

from tdrl_suite.agents import variable_utils, workers
from tdrl_suite.agents.backends import base

START_METHODS = ("spawn", "forkserver")


def _worker_main(conn, spec: workers.WorkerSpec):
    """A worker process: builds its parts, then serves ('variables' | 'episode' | 'close')."""
    variables = variable_utils.StaticVariableSource()
    try:
        worker = workers.EpisodeWorker(spec, variables)
    except Exception:  # Reported to the parent, which raises it.
        conn.send(("error", None, traceback.format_exc()))
        return
    while True:
        try:
            message = conn.recv()
        except EOFError:
            return
        if message[0] == "close":
            return
        if message[0] == "variables":
            variables.set(message[1])
            continue
        _, index, seed = message
        try:
            conn.send(("trajectory", index, worker.run_episode(seed)))
        except Exception:
            conn.send(("error", index, traceback.format_exc()))


class _Handle:
    def __init__(self, process, conn):
        self.process = process
        self.conn = conn
        self.episode = None  # (index, seed) while busy.


class MultiprocessSampler(base.Sampler):
    """A pool of actor processes running seeded episodes."""

    def __init__(
        self,
        spec: workers.WorkerSpec,
        num_workers: int,
        start_method: str = "spawn",
        max_restarts_per_collect: int | None = None,
    ):
        if start_method not in START_METHODS:
            raise ValueError(
                f"start_method {start_method!r} is not one of {START_METHODS} "
                "(fork is unsafe with JAX)"
            )
        if num_workers < 1:
            raise ValueError(f"num_workers must be at least 1, got {num_workers}")
        self._spec = spec
        self._num_workers = num_workers
        self._context = multiprocessing.get_context(start_method)
        self._max_restarts = (
            2 * num_workers if max_restarts_per_collect is None else max_restarts_per_collect
        )
        self._workers = [self._start() for _ in range(num_workers)]
        self.num_failures = 0

    def _start(self) -> _Handle:
        parent, child = self._context.Pipe(duplex=True)
        process = self._context.Process(target=_worker_main, args=(child, self._spec), daemon=True)
        process.start()
        child.close()
        return _Handle(process, parent)

    @property
    def worker_pids(self) -> list[int]:
        return [handle.process.pid for handle in self._workers]

    def _send(self, handle, message) -> bool:
        try:
            handle.conn.send(message)
            return True
        except (BrokenPipeError, ConnectionResetError, EOFError):
            return False

    def collect(self, source, episode_seeds):
        variables = base.pull_variables(source)
        version = variables["version"]
        pending = collections.deque(enumerate(int(seed) for seed in episode_seeds))
        results = {}
        restarts = 0
        for handle in list(self._workers):
            if not handle.process.is_alive() or not self._send(handle, ("variables", variables)):
                pending.extendleft(self._retire(handle))
        while len(results) < len(episode_seeds):
            while len(self._workers) < self._num_workers:
                restarts += 1
                if restarts > self._max_restarts:
                    raise RuntimeError(
                        f"actor processes died {restarts - 1} times in one collection; giving up"
                    )
                handle = self._start()
                self._workers.append(handle)
                self._send(handle, ("variables", variables))
            for handle in self._workers:
                if handle.episode is None and pending:
                    handle.episode = pending.popleft()
                    if not self._send(handle, ("episode",) + handle.episode):
                        pending.extendleft(self._retire(handle))
            busy = [handle for handle in self._workers if handle.episode is not None]
            waitables = [h.conn for h in busy] + [h.process.sentinel for h in busy]
            ready = set(connection.wait(waitables))
            for handle in busy:
                if handle.conn in ready or handle.conn.poll():
                    try:
                        kind, index, payload = handle.conn.recv()
                    except (EOFError, ConnectionResetError):
                        pending.extendleft(self._retire(handle))
                        continue
                    if kind == "error":
                        raise RuntimeError(f"actor process failed on episode {index}:\n{payload}")
                    results[index] = base.check_on_policy(payload, version)
                    handle.episode = None
                elif handle.process.sentinel in ready:
                    pending.extendleft(self._retire(handle))
        return [results[i] for i in range(len(episode_seeds))]

    def _retire(self, handle: _Handle) -> list:
        """Drops a dead worker; returns its unfinished episode to re-run elsewhere."""
        self.num_failures += 1
        self._workers.remove(handle)
        handle.process.join(timeout=1.0)
        logging.warning(
            "actor process %s died (exit code %s); re-running its episode %s elsewhere",
            handle.process.pid,
            handle.process.exitcode,
            handle.episode,
        )
        handle.conn.close()
        return [handle.episode] if handle.episode is not None else []

    def close(self):
        for handle in self._workers:
            self._send(handle, ("close",))
        for handle in self._workers:
            handle.process.join(timeout=5.0)
            if handle.process.is_alive():
                handle.process.terminate()
                handle.process.join()
            handle.conn.close()
        self._workers = []
