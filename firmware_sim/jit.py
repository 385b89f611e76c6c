"""The numerical core's compiler: numba's njit(cache=True), applied when a kernel is first called.

Kernels are plain-float functions decorated with @kernel. Nothing here imports numba until a kernel
runs, so commands that never fly a vehicle (`uvsitl plan`, `--help`) do not pay its import. On the
first call a kernel's callees are compiled first and put in place of their wrappers in its module,
so compiled code calls compiled code. numba compiles from wheels (no C compiler on the user's
machine); with NUMBA_DISABLE_JIT=1 the same source runs as plain Python, the reference the tests
compare the compiled path with. Kernels compile with numpy's error model (a float divided by zero gives
inf or NaN, as numpy does, rather than raising): a loop that could raise cannot be vectorised.

Compiled code is cached on disk. numba's cache notices a change to a kernel's own file but not to a
callee's in another file, nor to a row's layout (firmware_sim.layout) whose indices it compiles in, so each
kernel caches in a directory named for a hash of the source files of it, its callees and the rows they read,
under NUMBA_CACHE_DIR or the user's cache directory (writable even when the
package is installed read-only). The first compile of a process is announced once on stderr, a line as it
begins and one with its time when done; inside an announcing() block that time covers every compile up to the
block's end.
"""

from __future__ import annotations

import functools
import hashlib
import os
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from firmware_sim.layout import Layout

ANNOUNCE = "compiling the numerical core (first run only)..."  # a line of its own: a launcher reading lines sees it
COMPILED = "compiled the numerical core in {:.1f} s"
VECTOR_WIDTH = 4  # doubles in an AVX2 register: the width a kernel's vector_width usually asks for
_announced = False
_batch_began_s: float | None = None  # inside announcing(), once a compile was announced: when it began (perf_counter s)
_batching = False


class _Prange:
    """Placeholder for numba.prange inside kernels, swapped for it when the kernel is compiled."""


prange: Any = _Prange()


def cache_root() -> Path:
    """Where the compiled kernels go: NUMBA_CACHE_DIR, else $XDG_CACHE_HOME (default ~/.cache), under uvsitl/."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"]) / "uvsitl"
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "uvsitl" / "numba"


class Kernel:
    """A function compiled by numba on its first call; later calls go straight to the compiled code."""

    def __init__(self, fn: Callable, parallel: bool, counted: bool, vector_width: int) -> None:
        self.py_func, self.parallel, self.counted, self.vector_width = fn, parallel, counted, vector_width
        self._dispatcher: Any = None
        self._ready: Callable = self._first_call
        self._cache_dir = Path()
        functools.update_wrapper(self, fn)

    def _globals_named(self, kind: type) -> list[str]:
        g = self.py_func.__globals__
        return [name for name in self.py_func.__code__.co_names if isinstance(g.get(name), kind)]

    def source_files(self) -> set[str]:
        """The source files of this kernel, of every kernel it calls (directly or not) and of the rows they read."""
        files = {self.py_func.__code__.co_filename}
        g = self.py_func.__globals__
        for name in self._globals_named(Kernel):
            files |= g[name].source_files()
        for name in self._globals_named(Layout):
            files |= g[name].source_files()
        return files

    def dispatcher(self) -> Any:
        """numba's dispatcher of this kernel (created once), with its callees compiled and linked in first."""
        if self._dispatcher is None:
            import numba

            g = self.py_func.__globals__
            files = self.source_files() | {__file__}  # this file too: it holds the compile options
            for name in self._globals_named(Kernel):
                if isinstance(g[name], Kernel):  # not yet linked by another callee that calls it too
                    g[name] = g[name].dispatcher()
            for name in self._globals_named(_Prange):
                g[name] = numba.prange
            digest = hashlib.sha256(b"".join(Path(f).read_bytes() for f in sorted(files))).hexdigest()
            self._cache_dir = cache_root() / digest[:16]
            numba.config.CACHE_DIR = str(self._cache_dir)  # read when the dispatcher sets up its cache
            options = {} if self.counted else {"_nrt": False}  # numba's own switch for its runtime's counts
            self._dispatcher = numba.njit(cache=True, parallel=self.parallel, inline="always" if self.counted else
                                          "never", error_model="numpy", **options)(self.py_func)
            if self.vector_width and hasattr(self._dispatcher, "compile"):  # not under NUMBA_DISABLE_JIT
                self._dispatcher.compile = _forcing_width(self._dispatcher.compile, self.vector_width)
        return self._dispatcher

    def __call__(self, *args: Any) -> Any:
        return self._ready(*args)

    @property
    def loaded(self) -> bool:
        """True once a call has compiled (or loaded from the cache) the kernel: later calls pay no pause."""
        return self._ready != self._first_call

    def _first_call(self, *args: Any) -> Any:
        self._ready = self._prepare(args)
        return self._ready(*args)

    def _prepare(self, args: tuple) -> Callable:
        """The dispatcher, compiled (or loaded from the cache) for args; a real compile is announced once."""
        global _announced, _batch_began_s
        fn = self.dispatcher()
        if not hasattr(fn, "compile"):  # NUMBA_DISABLE_JIT: the plain Python function
            return fn
        import numba

        marker = self._cache_dir / f"{self.py_func.__module__}.{self.py_func.__qualname__}.compiled"
        signature = tuple(numba.typeof(a) for a in args)
        if marker.exists() or _announced:
            fn.compile(signature)
        else:
            _announced = True
            began = time.perf_counter()
            print(ANNOUNCE, file=sys.stderr, flush=True)
            fn.compile(signature)
            if _batching:
                _batch_began_s = began
            else:
                print(COMPILED.format(time.perf_counter() - began), file=sys.stderr, flush=True)
        try:
            marker.touch()
        except OSError:  # an unwritable cache: numba compiles every run and warns about it itself
            pass
        return fn


@contextmanager
def announcing() -> Iterator[None]:
    """A block that loads several kernels in a row (the SITL's warm-up): a first compile announced inside it is
    reported with the time of every compile up to the block's end, the wait the user actually sees."""
    global _batching, _batch_began_s
    _batching, _batch_began_s = True, None
    try:
        yield
    finally:
        if _batch_began_s is not None:
            print(COMPILED.format(time.perf_counter() - _batch_began_s), file=sys.stderr, flush=True)
        _batching, _batch_began_s = False, None


def _forcing_width(compile_: Callable, width: int) -> Callable:
    """compile_ (a numba dispatcher's compile) with LLVM's loop vectoriser forced to width while it runs.

    The cost model turns down the Monte-Carlo's loop over vehicles (uvsitl.offline.simulate.fly_lanes), which runs 3.2x
    faster vectorised. A forced width also lets LLVM reorder a loop's floating-point sums, so it is set for a
    kernel whose vectorisable loops sum nothing, and only while that kernel compiles (numba compiles it apart from
    its callers, even when called from compiled code). LLVM remarks on stderr about each loop a forced width
    cannot vectorise; those lines are dropped, the rest kept.
    """

    def compile_forced(signature: tuple) -> Any:
        import llvmlite.binding as llvm

        sys.stderr.flush()
        saved = os.dup(2)
        with tempfile.TemporaryFile() as caught:
            os.dup2(caught.fileno(), 2)
            llvm.set_option("", f"-force-vector-width={width}")
            try:
                return compile_(signature)
            finally:
                llvm.set_option("", "-force-vector-width=0")  # 0: the cost model's choice, LLVM's default
                os.dup2(saved, 2)
                os.close(saved)
                caught.seek(0)
                kept = [line for line in caught.read().decode(errors="replace").splitlines(keepends=True)
                        if not line.startswith("remark: ")]
                sys.stderr.write("".join(kept))

    return compile_forced


def set_threads(count: int | None) -> None:
    """Run parallel kernels on count of numba's threads (None: all of them, one per CPU)."""
    import numba

    most = numba.config.NUMBA_NUM_THREADS
    numba.set_num_threads(most if count is None else max(1, min(count, most)))


def kernel(fn: Callable | None = None, *, parallel: bool = False, counted: bool = True, vector_width: int = 0) -> Any:
    """Decorator: fn becomes a Kernel, compiled by numba (parallel: its prange loops on every core).

    A kernel is inlined into its callers. counted=False compiles it as a function of its own without numba's
    reference counts: every array handed down the kernels it calls costs an atomic count and a call otherwise,
    which in a loop over vehicles is most of the time and keeps the loop from vectorising. Such a kernel may
    not allocate (numba refuses to compile one that does); its callers allocate for it. vector_width: LLVM's
    loop vectoriser forced to that width while the kernel compiles (0: its cost model decides; see
    _forcing_width), for a kernel compiled apart (counted=False) whose loops sum nothing.
    """
    if fn is None:
        return lambda f: Kernel(f, parallel, counted, vector_width)
    return Kernel(fn, parallel, counted, vector_width)
