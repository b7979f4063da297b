"""furuta_gym.safeio: bounded reads, depth and alias limits, short quoting (issue 28)."""

import os

import pytest

from furuta_gym.safeio import (
    MAX_DEPTH,
    MAX_YAML_NODES,
    InputError,
    load_json,
    load_yaml,
    read_bytes,
    read_text,
    short,
)


def test_short_cuts_long_values_and_keeps_short_ones():
    assert short("abc") == "'abc'"
    text = short(list(range(10**6)))
    assert len(text) < 120 and text.startswith("[0, 1, 2") and "characters" in text
    assert short("x" * 1000).endswith("(1002 characters)")


def test_read_refuses_a_fifo_without_blocking_and_a_device(tmp_path):
    fifo = tmp_path / "f.json"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match=r"f\.json is not a regular file"):
        read_bytes(fifo)
    link = tmp_path / "z.json"
    link.symlink_to("/dev/zero")
    with pytest.raises(InputError, match=r"z\.json is not a regular file"):
        read_bytes(link)
    with pytest.raises(InputError, match="it is a directory"):
        read_bytes(tmp_path)
    with pytest.raises(FileNotFoundError):
        read_bytes(tmp_path / "missing")


def test_read_caps_the_size_and_names_non_utf8(tmp_path):
    path = tmp_path / "big.yml"
    path.write_bytes(b"a" * 101)
    assert read_bytes(path, limit=101) == b"a" * 101
    with pytest.raises(InputError, match="larger than 100 bytes"):
        read_bytes(path, limit=100)
    path.write_bytes(b"name: \xff\n")
    with pytest.raises(InputError, match=r"big.yml is not UTF-8 text \(byte 6"):
        read_text(path)


def test_json_depth_limit():
    assert load_json("[" * MAX_DEPTH + "]" * MAX_DEPTH, "f") is not None
    for depth in (MAX_DEPTH + 1, 100_000):
        with pytest.raises(InputError, match=f"f: nested deeper than {MAX_DEPTH}"):
            load_json("[" * depth + "]" * depth, "f")
    with pytest.raises(InputError, match=r"f: not valid JSON \(Extra data, line 2\)"):
        load_json("{}\n]", "f")


def test_yaml_depth_and_alias_limits():
    assert load_yaml("a: &x [1, 2]\nb: *x\n", "f") == {"a": [1, 2], "b": [1, 2]}
    assert load_yaml("", "f") is None
    with pytest.raises(InputError, match=f"f: nested deeper than {MAX_DEPTH} levels"):
        load_yaml("[" * 5000 + "]" * 5000, "f")
    items = ["&l0 [" + ", ".join(["lol"] * 9) + "]"]
    items += [f"&l{i} [" + ", ".join([f"*l{i - 1}"] * 9) + "]" for i in range(1, 9)]
    bomb = "[" + ", ".join(items) + "]"  # 9**9 strings from ~400 bytes
    with pytest.raises(InputError, match=f"aliases expand to more than {MAX_YAML_NODES}"):
        load_yaml(f"x: {bomb}\n", "f")
    with pytest.raises(InputError, match=r"f: not valid YAML \("):
        load_yaml("a: b: c", "f")
