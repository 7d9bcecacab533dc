"""What went wrong with an input, said so a person can find it: file, episode, field, reason.

A `Problem` never stops a conversion: the file or episode it names is skipped, the rest is converted, and
every problem lands in `meta/index_conversion_report.json` and the printed summary.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class Problem:
    file: str
    """Input file path as given (resolved)."""
    episode: str | None
    """Demo group name (`demo_3`), or None when the whole file is unusable."""
    field: str | None
    """The dataset / attribute at fault (`actions`, `states`, `obs/agentview_image`, `env_info`, ...)."""
    reason: str

    def __str__(self) -> str:
        where = self.file + (f" [{self.episode}]" if self.episode else "")
        return f"{where}{f' {self.field}' if self.field else ''}: {self.reason}"

    def to_dict(self) -> dict:
        return asdict(self)


class EpisodeError(ValueError):
    """An episode that cannot be converted; carries the field at fault."""

    def __init__(self, field: str | None, reason: str):
        super().__init__(f"{field}: {reason}" if field else reason)
        self.field = field
        self.reason = reason
