"""The campaign's own errors: :class:`CampaignFailed` (the campaign cannot finish: exit status 1)
and :class:`SetupFailed` (a group's base config cannot be built: its runs become error rows), and
how an exception is written into an error row (:func:`error_text`)."""

from __future__ import annotations

from ftqp.errors import FtqpError, RunFailed


class CampaignFailed(RunFailed):
    """The campaign itself could not finish (exit status 1): no cluster, mismatched workers, or
    runs left without a row."""


class SetupFailed(FtqpError):
    """The base config of a group could not be built: every run of it is an error row."""


def error_text(exc: BaseException) -> str:
    """An exception as an error row's ``error`` cell: its type and message."""
    return f"{type(exc).__name__}: {exc}".strip()


__all__ = ["CampaignFailed", "SetupFailed", "error_text"]
