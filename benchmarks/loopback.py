"""Run a command in a network namespace of its own that holds only the loopback interface.

Ray binds some of its services to the machine's interface address and probes
a public DNS address to find it. Every test and benchmark here that starts
Ray runs it through this helper instead, in a fresh network namespace
(``unshare --net``, then ``ip link set lo up``) where 127.0.0.1 is the only
address there is: Ray then binds it alone, and nothing leaves the machine.
Making a namespace needs root (or an unprivileged user namespace); where it
cannot be made, :func:`unavailable` says why and the Ray tests skip with that
reason. Nothing here ever falls back to the host's network.

    python -m benchmarks.loopback [--if-possible] COMMAND [ARG...]

runs COMMAND in such a namespace (exit status: COMMAND's), or exits 3 with
the reason when no namespace can be made. With ``--if-possible`` it then
prints the reason and runs COMMAND as it is: ``make test`` runs pytest so,
and the Ray tests make their own namespace through :func:`wrap` (or skip),
so Ray never meets the host's network either way.
"""

from __future__ import annotations

import functools
import shutil
import socket
import subprocess
import sys
from collections.abc import Sequence

__all__ = ["REFUSED", "isolated", "main", "unavailable", "wrap"]

#: exit status of ``python -m benchmarks.loopback`` when no namespace can be made
REFUSED = 3

_SCRIPT = 'ip link set lo up && exec "$@"'
_PROBE = "import socket, sys; sys.exit({n for _, n in socket.if_nameindex()} != {'lo'})"


def isolated() -> bool:
    """True when this process's network namespace holds the loopback interface alone."""
    try:
        names = {name for _, name in socket.if_nameindex()}
    except OSError:
        return False
    return names == {"lo"}


def _prefix() -> list[str]:
    return ["unshare", "--net", "--", "sh", "-c", _SCRIPT, "loopback"]


def wrap(argv: Sequence[str]) -> list[str]:
    """``argv`` run in a fresh loopback-only network namespace (see :func:`unavailable`)."""
    return [*_prefix(), *argv]


@functools.cache
def unavailable() -> str | None:
    """Why no loopback-only namespace can be made here, or None when one can (checked once:
    one is made, and its interfaces listed)."""
    for tool in ("unshare", "ip", "sh"):
        if shutil.which(tool) is None:
            return f"no {tool!r} command to make a loopback-only network namespace"
    probe = [sys.executable, "-c", _PROBE]
    try:
        done = subprocess.run(wrap(probe), capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"cannot make a loopback-only network namespace: {exc}"
    if done.returncode != 0:
        err = (done.stderr.strip().splitlines() or ["its interfaces are not lo alone"])[-1]
        return f"cannot make a loopback-only network namespace (unshare --net: {err})"
    return None


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command in ``argv`` in a loopback-only network namespace; return its exit status.

    Without a namespace it refuses, or with ``--if-possible`` first runs the command as it is.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0 if argv else 2
    if_possible = argv[0] == "--if-possible"
    if if_possible:
        argv = argv[1:]
    reason = unavailable()
    if reason is not None:
        print(f"benchmarks.loopback: {reason}", file=sys.stderr)
        if not if_possible:
            return REFUSED
        print("benchmarks.loopback: running it without a namespace", file=sys.stderr)
        return subprocess.call(argv)
    return subprocess.call(wrap(argv))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
