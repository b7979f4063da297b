"""Bounded reading of user-supplied files, and short quoting of values in messages (issue 28).

Every file the project reads from a user (scenario and hyperparameter YAML, a run's
metadata.json and policy.json, its weights) goes through :func:`read_bytes`: only a regular
file is read (a FIFO or a device is refused without blocking), and at most a size cap.
:func:`load_json` and :func:`load_yaml` then parse with a nesting-depth limit, and YAML with
a limit on the size that aliases expand to (a "billion laughs" is refused while it loads).
:func:`short` quotes a value in an error message, cut to about 80 characters.

The YAML loader lives here, the lowest layer that agents (``--hyperparams``) and
experiments (``--scenario-file``) both import without pulling in torch; ``yaml`` is
imported only when a YAML file is read.
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path
from typing import Any

__all__ = [
    "MAX_DEPTH",
    "MAX_FILE_BYTES",
    "MAX_YAML_NODES",
    "InputError",
    "load_json",
    "load_yaml",
    "read_bytes",
    "read_text",
    "short",
]

#: bytes read at most from a text input file (scenario, hyperparameter, metadata, policy)
MAX_FILE_BYTES = 4 * 2**20
#: deepest nesting of lists and mappings accepted in a JSON or YAML input
MAX_DEPTH = 64
#: most nodes (scalars, lists, mappings) a YAML document may hold once aliases are expanded
MAX_YAML_NODES = 100_000
#: characters of a value quoted in an error message
SHORT = 80


class InputError(ValueError):
    """An input file that cannot be read safely: the message names the file (one line)."""


def short(value: Any, limit: int = SHORT) -> str:
    """``repr(value)``, cut to about ``limit`` characters (``...`` and the full length).

    Lists, tuples and mappings longer than ``limit`` items are cut before ``repr``, so a
    huge value costs no more than a short one.
    """
    if isinstance(value, list | tuple) and len(value) > limit:
        value = tuple(value[:limit]) if isinstance(value, tuple) else list(value[:limit])
    elif isinstance(value, dict) and len(value) > limit:
        value = dict(list(value.items())[:limit])
    try:
        text = repr(value)
    except RecursionError:
        return f"<a {type(value).__name__} nested too deep to show>"
    if len(text) <= limit:
        return text
    return f"{text[: limit - 3]}... ({len(text)} characters)"


def read_bytes(path: str | Path, limit: int = MAX_FILE_BYTES, what: str = "file") -> bytes:
    """The content of ``path``, a regular file (symlinks followed) of at most ``limit`` bytes.

    Raises
    ------
    FileNotFoundError
        ``path`` does not exist (callers word this their own way).
    InputError
        ``path`` is not a regular file (a FIFO, a device, a directory), cannot be read, or
        is larger than ``limit`` bytes. A FIFO is refused without waiting for a writer.
    """
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except FileNotFoundError:
        raise
    except OSError as exc:
        raise InputError(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise InputError(f"cannot read {what} {path}: it is a directory")
        if not stat.S_ISREG(st.st_mode):
            raise InputError(f"{what} {path} is not a regular file")
        if st.st_size > limit:
            raise InputError(f"{what} {path} is larger than {limit} bytes ({st.st_size} bytes)")
        chunks, size = [], 0
        while size <= limit:
            chunk = os.read(fd, min(1 << 20, limit + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
        if size > limit:
            raise InputError(f"{what} {path} is larger than {limit} bytes")
        return b"".join(chunks)
    except OSError as exc:
        raise InputError(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    finally:
        os.close(fd)


def read_text(path: str | Path, limit: int = MAX_FILE_BYTES, what: str = "file") -> str:
    """:func:`read_bytes` decoded as UTF-8; a file that is not UTF-8 is an InputError
    naming it."""
    data = read_bytes(path, limit, what)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(
            f"{what} {path} is not UTF-8 text (byte {exc.start}: {exc.reason})"
        ) from None


def _depth(value: Any) -> int:
    """Nesting depth of lists and dicts in ``value`` (iterative: no recursion limit)."""
    deepest, stack = 0, [(value, 1)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict):
            children = list(item.values())
        elif isinstance(item, list):
            children = item
        else:
            continue
        deepest = max(deepest, depth)
        if depth > MAX_DEPTH:
            return depth
        stack.extend((child, depth + 1) for child in children)
    return deepest


def load_json(text: str, where: str | Path) -> Any:
    """Parse JSON ``text`` read from ``where``, nested at most :data:`MAX_DEPTH` deep.

    Raises
    ------
    InputError
        Not valid JSON (the message names the line), or nested too deep.
    """
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{where}: not valid JSON ({exc.msg}, line {exc.lineno})") from None
    except RecursionError:
        raise InputError(f"{where}: nested deeper than {MAX_DEPTH} levels") from None
    if _depth(value) > MAX_DEPTH:
        raise InputError(f"{where}: nested deeper than {MAX_DEPTH} levels")
    return value


def _bounded_loader(text: str, where: str) -> Any:
    import yaml

    class Loader(yaml.SafeLoader):
        """SafeLoader that counts nesting while composing (the composer recurses)."""

        depth = 0

        def compose_node(self, parent: Any, index: Any) -> Any:
            self.depth += 1
            if self.depth > MAX_DEPTH:
                mark = self.peek_event().start_mark
                raise InputError(
                    f"{where}: nested deeper than {MAX_DEPTH} levels (line {mark.line + 1})"
                )
            try:
                return super().compose_node(parent, index)
            finally:
                self.depth -= 1

    return Loader(text)


def _expanded_size(node: Any, where: str) -> int:
    """Nodes of a composed YAML graph once every alias is expanded (memoized by node)."""
    sizes: dict[int, int] = {}

    def size(n: Any) -> int:
        key = id(n)
        if key not in sizes:
            value = n.value
            if isinstance(value, list):
                children = [
                    c for item in value for c in (item if isinstance(item, tuple) else (item,))
                ]
                sizes[key] = 1 + sum(size(c) for c in children)
            else:
                sizes[key] = 1
            if sizes[key] > MAX_YAML_NODES:
                raise InputError(
                    f"{where}: aliases expand to more than {MAX_YAML_NODES} values "
                    f"(line {n.start_mark.line + 1})"
                )
        return sizes[key]

    return size(node)


def load_yaml(text: str, where: str | Path) -> Any:
    """Parse YAML ``text`` read from ``where`` with the safe loader, within the limits.

    Aliases may not expand to more than :data:`MAX_YAML_NODES` values, nor nesting go
    deeper than :data:`MAX_DEPTH`; both are checked on the composed node graph, before any
    Python object is built.

    Raises
    ------
    InputError
        Not valid YAML (the message holds the parser's first line), or past a limit.
    """
    import yaml

    where = str(where)
    loader = _bounded_loader(text, where)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _expanded_size(node, where)
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"{where}: not valid YAML ({short(detail, 200)})") from None
    except RecursionError:
        raise InputError(f"{where}: nested deeper than {MAX_DEPTH} levels") from None
    finally:
        loader.dispose()
