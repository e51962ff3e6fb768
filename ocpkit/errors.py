"""The exceptions ocpkit raises.

Each subclasses the builtin that a caller would catch anyway (as python-control's
``ControlDimension(ValueError)`` does), so ``except ValueError`` keeps working.
"""

from __future__ import annotations

__all__ = ["DimensionError", "OCPDefinitionError", "SolveError", "OptionError", "StoreError"]


class DimensionError(ValueError):
    """An array has the wrong shape or length for the model it is used with."""


class OCPDefinitionError(ValueError):
    """A problem statement, a transcription or a name in it is invalid."""


class SolveError(RuntimeError):
    """A solver did not converge; raised by `Solution.raise_for_status`."""


class OptionError(TypeError):
    """An unknown keyword argument or solver option name."""


class StoreError(OSError):
    """A study's result file cannot be read or written (a read-only folder, a full disk).

    One line naming the folder and the system's reason; ``errno`` is the system's. What the
    file holds is kept: the same study run again resumes from it. ``unsaved`` holds the
    records finished but not written (re-run on resume).

    Parameters
    ----------
    message : str
        The one line.
    errno : int, optional
        The system's error number (``errno.ENOSPC``, ``errno.EROFS``, ...).
    folder : str, optional
        The results folder.
    """

    def __init__(self, message: str, errno: int | None = None, folder: str | None = None
                 ) -> None:
        super().__init__(message)
        self.errno = errno
        self.folder = folder
        self.unsaved: list = []

    def __str__(self) -> str:
        return str(self.args[0])
