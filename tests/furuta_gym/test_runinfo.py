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


def _dead_pid():
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_orphan_temp_files_are_removed_only_if_ours_and_only_in_the_directory(tmp_path):
    from furuta_gym.runinfo import remove_orphan_temp_files, temp_path

    dead = _dead_pid()
    ours = tmp_path / f".model.zip.furuta-{dead}-0123456789ab.tmp"
    ours.write_text("a killed writer's")
    ours_dir = tmp_path / f".64.furuta-{dead}-ba9876543210.tmp"
    (ours_dir / "sub").mkdir(parents=True)
    (ours_dir / "sub" / "model.zip").write_text("x")
    live = temp_path(tmp_path / "live.csv")  # this process's: a live writer's
    live.write_text("being written")
    assert str(os.getpid()) in live.name and live.name.endswith(".tmp")
    # The reproduction: a user's files, and look-alikes of ours below DIR.
    (tmp_path / "p" / "s").mkdir(parents=True)
    (tmp_path / "p" / "s" / ".draft.tmp").write_text("user")
    (tmp_path / ".build.tmp").mkdir()
    (tmp_path / ".build.tmp" / "x").write_text("user")
    (tmp_path / ".notes.txt.abc123.tmp").write_text("user")  # the old pattern, not ours
    (tmp_path / "p" / f".x.furuta-{dead}-0123456789ab.tmp").write_text("below DIR: untouched")
    (tmp_path / "model.zip").write_text("keep")
    removed = remove_orphan_temp_files(tmp_path)
    assert sorted(removed) == sorted([ours, ours_dir])
    assert not ours.exists() and not ours_dir.exists()
    assert live.read_text() == "being written"
    assert (tmp_path / "p" / "s" / ".draft.tmp").read_text() == "user"
    assert (tmp_path / ".build.tmp" / "x").read_text() == "user"
    assert (tmp_path / ".notes.txt.abc123.tmp").exists()
    assert (tmp_path / "p" / f".x.furuta-{dead}-0123456789ab.tmp").exists()


def test_a_symlinked_orphan_name_is_unlinked_not_followed(tmp_path):
    from furuta_gym.runinfo import remove_orphan_temp_files

    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "precious").write_text("user")
    run = tmp_path / "run"
    run.mkdir()
    link = run / f".x.furuta-{_dead_pid()}-0123456789ab.tmp"
    link.symlink_to(outside, target_is_directory=True)
    assert remove_orphan_temp_files(run) == [link]
    assert not os.path.lexists(link) and (outside / "precious").read_text() == "user"


@pytest.mark.parametrize("kind", ["fifo", "symlink", "directory"])
def test_an_output_that_is_not_a_regular_file_is_refused_not_replaced(tmp_path, kind):
    from furuta_gym.runinfo import OutputRefused, atomic_write_set

    target = tmp_path / "out.png"
    real = tmp_path / "real.png"
    real.write_text("user")
    if kind == "fifo":
        os.mkfifo(target)
    elif kind == "symlink":
        target.symlink_to(real)
    else:
        target.mkdir()
    before = os.lstat(target)
    with pytest.raises(OutputRefused, match=f"{target} exists and is a"):
        atomic_write(target, b"png")
    with pytest.raises(OutputRefused):
        atomic_write_set(tmp_path, {"a.csv": "x", "out.png": b"png"})
    after = os.lstat(target)
    assert (after.st_ino, after.st_mode) == (before.st_ino, before.st_mode)
    assert real.read_text() == "user"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.png", "real.png"]


def test_a_file_set_is_written_whole_or_the_old_one_stays(tmp_path, monkeypatch):
    import errno

    import furuta_gym.runinfo as runinfo

    old = {"a.csv": "old a", "b.csv": "old b", "c.json": "old c"}
    new = {"a.csv": "new a", "b.csv": "new b", "c.json": "new"}
    runinfo.atomic_write_set(tmp_path, {**old, "c.json": b"old c"})

    def fails(name, bad):  # write the new set with os.<name> replaced by ``bad``
        monkeypatch.setattr(runinfo.os, name, bad)
        with pytest.raises(OSError):
            runinfo.atomic_write_set(tmp_path, new)
        monkeypatch.undo()
        assert {p.name: p.read_text() for p in tmp_path.iterdir()} == old

    real_fsync, real_replace = os.fsync, os.replace
    calls = []

    def full(fd):  # the disk fills up at the second file
        calls.append(fd)
        if len(calls) == 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        real_fsync(fd)

    fails("fsync", full)
    moves = []

    def flaky(src, dst):  # 3 old files aside, the first new one in, then a failure
        moves.append(dst)
        if len(moves) == 5:
            raise OSError(errno.EIO, "Input/output error")
        real_replace(src, dst)

    fails("replace", flaky)  # a rename that fails half-way through puts the old set back
    assert len(moves) > 5  # the old set was renamed back
    runinfo.atomic_write_set(tmp_path, new)
    assert {p.name: p.read_text() for p in tmp_path.iterdir()} == new
