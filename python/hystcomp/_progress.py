"""Progress bars: when to show one, and the bar itself (tqdm on stderr)."""

from __future__ import annotations

import os
import sys

NO_PROGRESS_ENV = "HYSTCOMP_NO_PROGRESS"
"""An environment variable that, set to anything but ``""`` or ``"0"``, turns off
the bars that would show by default (``progress=None``); the sweep engines set it
in their workers, whose stderr is not the user's."""


def use_progress(progress) -> bool:
    """Whether to show a progress bar: ``progress`` itself when it is given;
    for ``None``, when stderr is a terminal and :data:`NO_PROGRESS_ENV` is unset."""
    if progress is not None:
        return bool(progress)
    if os.environ.get(NO_PROGRESS_ENV, "") not in ("", "0"):
        return False
    try:
        return sys.stderr is not None and sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


class _NoBar:
    """What :func:`bar` returns when no bar is shown: every call does nothing."""

    def update(self, n: int = 1) -> None:
        pass

    def set_postfix_str(self, s: str) -> None:
        pass

    def close(self) -> None:
        pass


def bar(progress, *, total: int, desc: str, unit: str):
    """A tqdm bar on stderr when :func:`use_progress` says so, else one that does
    nothing; the caller closes it."""
    if not use_progress(progress):
        return _NoBar()
    from tqdm.auto import tqdm  # deferred: slow to import, and only with a bar

    return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, leave=False)
