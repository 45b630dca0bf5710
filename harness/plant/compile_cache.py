"""The compiled kernels' on-disk cache (harness.plant.kernels), which can cost a recompile but never the run.

numba caches a ``cache=True`` function in the first folder it can write to: ``$NUMBA_CACHE_DIR``, the source's
``__pycache__``, the user's cache folder (numba.core.caching's locators). Left to itself it fails a run in two
ways: with no such folder (a read-only install run by a user with no writable home) the decorator raises
"cannot cache function ...: no locator available" as the kernels are imported, and a truncated or corrupted
index (``.nbi``) or data file (``.nbc``) raises an unpickling error at every later first call, until the files
are deleted. Here each kernel gets numba's own cache (``FunctionCache``, what ``cache=True`` installs) with
those failures caught:

- no folder: the kernels are compiled in memory (no cache), as with ``cache=False``;
- a cache that cannot be read: the kernel is compiled again, and its index is written afresh so that the new
  code replaces the bad files;
- a cache that cannot be written: the kernel compiled in memory is used and the cache left alone.

Each is said once a process, on one line of the harness's messages (harness.console.say, ``err``).
``NUMBA_DISABLE_JIT=1`` returns the functions as they are, as numba does.
"""

from __future__ import annotations

import numba
from numba.core.caching import FunctionCache
from numba.core.dispatcher import Dispatcher

_SAID: set[str] = set()  # what this process has said, once each


def say_once(kind: str, text: str) -> None:
    """``text`` on one line of the harness's messages, the first time this process has a ``kind`` to say."""
    if kind not in _SAID:
        _SAID.add(kind)
        from harness.console import say

        say(f"note: {text}", err=True)


def _detail(exc: BaseException) -> str:
    """An exception in a few words on one line (LLVM's messages hold newlines)."""
    return f"{type(exc).__name__}: {' '.join(str(exc).split()) or 'no detail'}"


class GuardedCache(FunctionCache):
    """numba's on-disk cache of one function, whose reading or writing failing costs a recompile."""

    def load_overload(self, sig, target_context):
        try:
            return super().load_overload(sig, target_context)
        except Exception as exc:  # a truncated or corrupted .nbi or .nbc: UnpicklingError, EOFError, ValueError ...
            try:
                self.flush()  # a fresh, empty index: the recompiled kernel is saved over the bad files
                rewrite = "compiling the kernels again and rewriting it"
            except Exception:
                self.disable()
                rewrite = "compiling the kernels again in memory (it cannot be rewritten)"
            say_once("unreadable", f"the compiled plant's cache in {self.cache_path} could not be read "
                                   f"({_detail(exc)}); {rewrite}.")
            return None

    def save_overload(self, sig, data):
        try:
            super().save_overload(sig, data)
        except Exception as exc:  # the folder became read-only, full, or was removed
            self.disable()
            say_once("unwritable", f"the compiled plant's cache in {self.cache_path} could not be written "
                                   f"({_detail(exc)}); the kernels are compiled in memory this run.")


def compiled(function, **options):
    """``numba.njit(cache=True, **options)(function)``, its cache a GuardedCache, or none (said once) when numba
    finds no folder it can write the cache to."""
    dispatcher = numba.njit(cache=False, **options)(function)
    if not isinstance(dispatcher, Dispatcher):  # NUMBA_DISABLE_JIT=1: the function itself
        return dispatcher
    try:
        dispatcher._cache = GuardedCache(function)  # what Dispatcher.enable_caching installs, guarded
    except (RuntimeError, OSError) as exc:  # "cannot cache function ...: no locator available for file ..."
        say_once("no-cache", f"no folder to cache the compiled plant in ({_detail(exc)}; NUMBA_CACHE_DIR, the package's "
                             "__pycache__ and the user's cache folder were tried); the kernels are compiled in memory "
                             "every run.")
    return dispatcher


def kernel(function):
    """A kernel of harness.plant.kernels: numba's njit, cached on disk (beside its file, or where numba's cache
    rule puts it: docs/model.md); floating-point errors give inf and NaN as numpy's do (a diverging case is the
    runner's to stop)."""
    return compiled(function, nogil=True, error_model="numpy")


def part(function):
    """A kernel inlined into the kernels that call it (numba's inlining of its own IR): the small functions of
    every stage, and what runs once a case a step (a call's arguments cost more than these functions' work)."""
    return compiled(function, nogil=True, error_model="numpy", inline="always")
