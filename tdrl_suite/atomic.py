"""Atomic file writes: readers see the old file or the new one, never a partial one.

Every artefact the project writes (checkpoints, libraries, demonstrations, configs,
metrics, videos) goes through here: a temporary file beside the target, renamed over
it only once complete, and removed if anything fails.
"""

import contextlib
import os
import tempfile


@contextlib.contextmanager
def atomic_path(path, suffix: str = ""):
    """Yields a temporary path beside `path` for a writer that opens files itself
    (e.g. an encoder); on success it is renamed over `path`, on failure removed."""
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    handle, temporary = tempfile.mkstemp(
        dir=directory, prefix=f".{os.path.basename(path)}.", suffix=f".tmp{suffix}")
    os.close(handle)
    try:
        yield temporary
        os.chmod(temporary, 0o644)
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)
        raise


@contextlib.contextmanager
def atomic_open(path, mode: str = "wb", **open_kwargs):
    """Opens a temporary file beside `path`; on success it is flushed to disk and
    renamed over `path`, on failure removed."""
    with atomic_path(path) as temporary:
        with open(temporary, mode, **open_kwargs) as file:
            yield file
            file.flush()
            os.fsync(file.fileno())
