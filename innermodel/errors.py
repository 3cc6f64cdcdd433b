"""Error type raised by every part of the innermodel package."""

from __future__ import annotations


class InnerModelError(ValueError):
    """A problem with an InnerModel file or with a request made to a model.

    ``path`` and ``line`` locate the problem in a file when there is one
    (both ``None`` for API misuse such as an unknown id).  The message then
    starts with ``"<path>:<line>: "``.
    """

    def __init__(self, message: str, *, path: str | None = None, line: int | None = None) -> None:
        self.path = path
        self.line = line
        self.reason = message
        if path is not None and line is not None:
            text = f"{path}:{line}: {message}"
        elif path is not None:
            text = f"{path}: {message}"
        else:
            text = message
        super().__init__(text)
