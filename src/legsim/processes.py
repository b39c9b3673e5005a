"""Where legsim runs: whether this is a spawned worker process rather than the user's own."""

from __future__ import annotations

import sys

__all__ = ["in_spawned_process", "MAIN_GUARD_HINT"]

#: what a script that starts worker processes must do
MAIN_GUARD_HINT = 'put the code that starts it under `if __name__ == "__main__":`'


def in_spawned_process() -> bool:
    """True in a process multiprocessing started, also while a spawned one re-imports the script
    that started it (before it knows its parent; its main module is then named ``__mp_main__``,
    while in the user's own process the alias ``__mp_main__`` is the ``__main__`` module itself)."""
    import multiprocessing

    if multiprocessing.parent_process() is not None and multiprocessing.current_process().name != "MainProcess":
        return True
    module = sys.modules.get("__mp_main__")
    return module is not None and getattr(module, "__name__", None) == "__mp_main__"
