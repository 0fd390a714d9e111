"""phyplan_envs.files: atomic writes and the cache folder."""
import os
from pathlib import Path

import pytest

from phyplan_envs.files import atomic_path, atomic_write, cache_dir


def test_text_and_bytes_replace_the_file_whole(tmp_path):
    path = tmp_path / "new" / "folder" / "table.json"  # missing folders are created
    atomic_write(path, "{\"a\": 1}\n")
    assert path.read_text() == "{\"a\": 1}\n"
    atomic_write(path, b"\x00\x01binary")
    assert path.read_bytes() == b"\x00\x01binary"
    assert os.listdir(path.parent) == ["table.json"]  # no temporary file left


def test_an_interrupted_write_leaves_the_old_file(tmp_path):
    path = tmp_path / "model.pt"
    path.write_text("old")
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(path) as temporary:
            temporary.write_text("half of the new")
            raise KeyboardInterrupt  # e.g. Ctrl-C, or the harness killing the process at a deadline
    assert path.read_text() == "old"
    assert os.listdir(tmp_path) == ["model.pt"]


def test_the_written_file_has_the_usual_permissions(tmp_path):
    umask = os.umask(0o022)
    try:
        atomic_write(tmp_path / "report.md", "text")
    finally:
        os.umask(umask)
    assert (tmp_path / "report.md").stat().st_mode & 0o777 == 0o644  # not tempfile's 0600


def test_anything_but_text_or_bytes_is_refused_before_writing(tmp_path):
    with pytest.raises(TypeError, match="str or bytes, got dict"):
        atomic_write(tmp_path / "x.json", {"a": 1})
    assert not list(tmp_path.iterdir())


def test_cache_dir_follows_the_environment_at_each_call(monkeypatch, tmp_path):
    monkeypatch.setenv("PHYPLAN_CACHE_DIR", str(tmp_path))
    assert cache_dir() == tmp_path
    monkeypatch.delenv("PHYPLAN_CACHE_DIR")
    assert cache_dir() == Path.home() / ".cache" / "phyplan"
