"""The two errors the ``furuta`` command turns into exit statuses; imports nothing of the project.

Every module of :mod:`experiments` raises them from here (the command line,
:mod:`experiments.cli`, re-exports them): a library module raising a usage
error need not import the command line.

* :class:`UsageError` -- a bad argument found after parsing: exit status 2.
* :class:`JobFailed` -- a job of an executor raised (or its worker died past
  the retries): exit status 1, naming the job and the worker's error.
"""

from __future__ import annotations

__all__ = ["JobFailed", "UsageError"]


class UsageError(Exception):
    """A bad argument found after parsing (exit status 2)."""


class JobFailed(RuntimeError):
    """A job raised (or its worker died past the retries): names the job and the error.

    Attributes
    ----------
    job : str
        The job's name.
    error : str
        The worker's error, ``Type: message``.
    """

    def __init__(self, job: str, error: str) -> None:
        super().__init__(f"job {job!r} failed: {error}")
        self.job = job
        self.error = error
