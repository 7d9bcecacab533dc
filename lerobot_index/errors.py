"""`UserError`: something the user gave or asked for is wrong, said in one line with what to do.

`lerobot-index` prints it as `error: <what> (<where>); <what to do>` and exits non-zero, with no traceback
(`--debug` shows one). Raised before work starts wherever the settings can be checked up front.
"""

from __future__ import annotations


class UserError(ValueError):
    """A wrong setting or input: `what` went wrong, `where` (file, episode, field, flag), `fix` to do."""

    def __init__(self, what: str, where: str | None = None, fix: str | None = None):
        self.what, self.where, self.fix = what, where, fix
        super().__init__(what + (f" ({where})" if where else "") + (f"; {fix}" if fix else ""))


def require(condition: bool, what: str, where: str | None = None, fix: str | None = None) -> None:
    """Raise `UserError(what, where, fix)` unless `condition`."""
    if not condition:
        raise UserError(what, where, fix)
