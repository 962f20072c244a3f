"""Atomic writes leave the old file or the new one, never a partial one."""

import os

import pytest

from tdrl_suite import atomic


def test_complete_write_replaces_the_file(tmp_path):
    target = tmp_path / "sub" / "data.bin"
    with atomic.atomic_open(target) as f:
        f.write(b"new")
    assert target.read_bytes() == b"new"
    assert os.listdir(target.parent) == ["data.bin"]


def test_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "data.txt"
    target.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic.atomic_open(target, "w") as f:
            f.write("half")
            raise RuntimeError("interrupted")
    assert target.read_text() == "old"
    assert os.listdir(tmp_path) == ["data.txt"]


def test_atomic_path_for_writers_that_open_files_themselves(tmp_path):
    target = tmp_path / "clip.mp4"
    with atomic.atomic_path(target, suffix=".mp4") as temporary:
        assert temporary.endswith(".mp4") and not target.exists()
        with open(temporary, "wb") as f:
            f.write(b"frames")
    assert target.read_bytes() == b"frames"
