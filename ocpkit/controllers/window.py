"""`RecentList`: a list that keeps only its last `maxlen` entries, for the records a
long-running controller appends at every step (an MPC over 100,000 re-plans must not grow
by a few hundred bytes a step).
"""

from __future__ import annotations

from typing import Generic, TypeVar

__all__ = ["RecentList"]

_T = TypeVar("_T")


class RecentList(list[_T], Generic[_T]):
    """A ``list`` that drops its oldest entries past `maxlen` (indexing and slicing as for
    any list: ``[0]`` is the oldest kept, ``[-1]`` the newest).

    The oldest entries are dropped in batches of ``maxlen // 16`` (so that an append costs
    no copy of the whole list): between `maxlen` and ``maxlen + maxlen // 16`` entries are
    kept, the latest always; exactly `maxlen` below 16.

    Parameters
    ----------
    maxlen : int or None
        The most entries kept (up to the batch); None keeps all.
    """

    def __init__(self, maxlen: int | None) -> None:
        super().__init__()
        self.maxlen = maxlen
        self._slack = 0 if maxlen is None else maxlen // 16
        #: How many entries were dropped since the list was made.
        self.dropped = 0

    def append(self, item: _T) -> None:
        """Append `item`, dropping the oldest entries once past ``maxlen`` plus the batch."""
        super().append(item)
        if self.maxlen is not None and len(self) > self.maxlen + self._slack:
            extra = len(self) - self.maxlen
            del self[:extra]
            self.dropped += extra
