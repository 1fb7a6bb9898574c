"""What the command line shows on stderr besides errors: warnings as one line, a busy indicator."""

from __future__ import annotations

import logging
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

__all__ = ["busy", "show_warning"]

logger = logging.getLogger("pwaopt.cli")


def show_warning(message: Any, category: type, filename: str, lineno: int, file: Any = None,
                 line: str | None = None) -> None:
    """A :data:`warnings.showwarning` that prints ``pwaopt: warning: CATEGORY: message`` on one line."""
    text = " ".join(str(message).split())
    print(f"pwaopt: warning: {category.__name__}: {text}", file=sys.stderr if file is None else file)


@contextmanager
def busy(desc: str) -> Iterator[None]:
    """Show ``desc`` and the elapsed time on stderr while the block runs (on a terminal only)."""
    from pwaopt import progress

    logger.info("%s ...", desc)
    if not progress.is_enabled():
        yield
        return
    from tqdm.auto import tqdm

    bar = tqdm(total=None, desc=desc, file=sys.stderr, leave=False, bar_format="{desc}: {elapsed} elapsed")
    stop = threading.Event()

    def tick() -> None:
        while not stop.wait(0.5):
            bar.refresh()

    thread = threading.Thread(target=tick, daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()
        bar.close()
