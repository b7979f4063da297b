import json
import os
import stat

import pytest

from furuta_gym.runinfo import atomic_open, atomic_write, atomic_write_json, provenance


def test_atomic_write_replaces_and_keeps_a_normal_mode(tmp_path):
    path = tmp_path / "sub" / "a.txt"
    atomic_write(path, "one")
    atomic_write(path, b"two")
    assert path.read_bytes() == b"two"
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~mask
    assert [p.name for p in path.parent.iterdir()] == ["a.txt"]  # no temporary left


def test_interrupted_write_leaves_the_old_file(tmp_path):
    path = tmp_path / "a.json"
    atomic_write_json(path, {"x": 1})
    with pytest.raises(RuntimeError), atomic_open(path, "w") as f:
        f.write('{"x": 2')
        raise RuntimeError("killed")
    assert json.loads(path.read_text()) == {"x": 1}
    assert len(list(tmp_path.iterdir())) == 1


def test_json_has_no_nan_and_provenance_names_versions(tmp_path):
    path = atomic_write_json(tmp_path / "b.json", {"a": float("nan"), "b": [1.0, float("inf")]})
    assert json.loads(path.read_text()) == {"a": None, "b": [1.0, None]}
    info = provenance()
    assert info["versions"]["numpy"] and info["python"]
    assert "git_commit" in info and "git_dirty" in info
    with pytest.raises(ValueError):
        with atomic_open(tmp_path / "c", "a"):
            pass


def _fake_lock(directory, pid, host=None):
    import json
    import socket

    directory.mkdir(parents=True, exist_ok=True)
    holder = {"pid": pid, "host": host or socket.gethostname(), "since": "then"}
    (directory / ".lock").write_text(json.dumps(holder))


def test_directory_lock_excludes_a_live_writer_and_takes_over_a_dead_ones(tmp_path):
    import subprocess

    from furuta_gym.runinfo import DirectoryLocked, directory_lock

    run = tmp_path / "run"
    with directory_lock(run) as lock:
        assert lock.is_file() and str(os.getpid()) in lock.read_text()
        (run / "file").write_text("x")
    assert not lock.exists() and (run / "file").exists()
    with directory_lock(tmp_path / "empty"):
        pass
    assert not (tmp_path / "empty").exists()  # created for nothing: removed again

    other = subprocess.Popen(["sleep", "30"])
    try:
        _fake_lock(run, other.pid)
        with pytest.raises(DirectoryLocked, match=f"pid {other.pid} on "):
            with directory_lock(run):
                pass
        _fake_lock(run, other.pid, host="elsewhere")  # cannot tell: held
        with pytest.raises(DirectoryLocked, match="elsewhere"):
            with directory_lock(run):
                pass
    finally:
        other.kill()
        other.wait()
    _fake_lock(run, other.pid)  # the process is gone: a stale lock
    with directory_lock(run) as lock:
        assert str(os.getpid()) in lock.read_text()
    with pytest.raises(OSError):
        with directory_lock(run / "file"):  # a file, not a directory
            pass


def test_orphan_temp_files_are_removed(tmp_path):
    from furuta_gym.runinfo import remove_orphan_temp_files

    (tmp_path / "checkpoints" / ".64.tmp-123").mkdir(parents=True)
    (tmp_path / "checkpoints" / ".64.tmp-123" / "model.zip").write_text("x")
    (tmp_path / ".model.zip.abc123.tmp").write_text("x")
    (tmp_path / "model.zip").write_text("keep")
    (tmp_path / "checkpoints" / "64").mkdir()
    removed = remove_orphan_temp_files(tmp_path)
    assert len(removed) == 2
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["64", "checkpoints", "model.zip"]
