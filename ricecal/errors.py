"""The one error hierarchy of ricecal.

Every error a user can cause or meet carries a message that says what is wrong and
how to fix it, naming the YAML key or the file. The CLI prints ``str(err)`` on one
line and exits with ``err.exit_code``.
"""

from __future__ import annotations


class RicecalError(Exception):
    """Base of all ricecal errors."""

    exit_code = 1


class InputError(RicecalError):
    """Bad input from the user: a design, a recording, a photo, a table (exit 2)."""

    exit_code = 2


class ConfigError(InputError):
    """A design or site setting is invalid; the message names the key."""

    def __init__(self, key: str, problem: str, source: str | None = None):
        self.key = key
        self.problem = problem
        self.source = source
        where = f"{source}: " if source else ""
        super().__init__(f"{where}{key}: {problem}")


class DeckError(InputError):
    """A value cannot be rendered safely into a LIGGGHTS deck."""


class RunError(RicecalError):
    """A simulation could not be run or did not finish (exit 3)."""

    exit_code = 3


class CampaignStop(RunError):
    """A calibration campaign cannot go on (too few usable runs, runs busy in another process,
    runs not made yet for a report); the report says why (exit 3)."""


class EngineNotFoundError(RunError):
    """The LIGGGHTS executable named by the site settings is not there."""


class ResultError(RicecalError):
    """A result file or dump is missing, truncated or inconsistent."""

    exit_code = 3
