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
