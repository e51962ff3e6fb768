"""`RecentList`: a list that keeps only its last `maxlen` entries, for the records a
long-running controller appends at every step (an MPC over 100,000 re-plans must not grow
by a few hundred bytes a step)."""

from __future__ import annotations

from typing import Any

__all__ = ["RecentList"]


class RecentList(list):
    """A ``list`` that drops its oldest entries past `maxlen` (indexing and slicing as for
    any list: ``[0]`` is the oldest kept, ``[-1]`` the newest).

    Parameters
    ----------
    maxlen : int or None
        The most entries kept; None keeps all.
    """

    def __init__(self, maxlen: int | None) -> None:
        super().__init__()
        self.maxlen = maxlen
        #: How many entries were dropped since the list was made.
        self.dropped = 0

    def append(self, item: Any) -> None:
        super().append(item)
        if self.maxlen is not None and len(self) > self.maxlen:
            extra = len(self) - self.maxlen
            del self[:extra]
            self.dropped += extra
