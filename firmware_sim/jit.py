"""The numerical core's compiler: numba's njit with its disk cache, applied when a kernel is first called.

Kernels are plain-float functions decorated with @kernel. Nothing here imports numba until a kernel
runs compiled, so commands that never fly a vehicle (`uvsitl plan`, `--help`) do not pay its import. On the
first call a kernel's callees are compiled first and put in place of their wrappers in its module,
so compiled code calls compiled code. numba compiles from wheels (no C compiler on the user's
machine). Kernels compile with numpy's error model (a float divided by zero gives inf or NaN, as numpy
does, rather than raising): a loop that could raise cannot be vectorised.

The same source also runs as plain Python: with NUMBA_DISABLE_JIT=1 (the reference the tests compare the
compiled path with) and inside a plain_python() block, which a process uses when its kernels run too seldom
to repay loading the compiler (a paced `uvsitl run`: numba and LLVM take ~0.5 s and ~100 MB to load). Either
way numba is not imported.

Each kernel compiles as a function of its own, which LLVM inlines into its callers where it pays: numba's
copying of callees into their callers' IR (its inline="always") costs more, for the SITL's plant alone 9 s of
a paced first run's 12 s of CPU. The exceptions: a kernel marked inline, so small a call costs more than its
body, is copied into every caller; and a kernel with a forced vector width (the Monte Carlo's lanes) gets every
counted kernel it calls copied into it, each straight into its own body (not first into another callee): LLVM
vectorises such a loop only with every step of it in sight. A flattened kernel (the unpaced SITL's spans, simulate's dive) has
LLVM inline every callee into it, which costs a fraction of numba's copying.

Compiled code is cached on disk. numba's cache notices a change to a kernel's own file but not to a
callee's in another file, nor to a row's layout (firmware_sim.layout) whose indices it compiles in, nor to a
NamedTuple's fields it makes of a plain tuple, so each kernel caches in a directory named for a hash of the source
files of it, its callees, the rows they read and the NamedTuples they make, under NUMBA_CACHE_DIR or the user's
cache directory (writable even when the package is installed read-only); a save there holds a lock, which
numba's own does not, so processes compiling at once cannot mix their entries. The first compile of a process is
announced once on stderr, a line as it begins and one with its time when done; inside an announcing() block that
time covers every compile up to the block's end.

A warm start loads what its kernels run and no more: numba imported without scipy (_numba), arguments typed
without numpy.ma (_arg_type), the cached kernels loaded without refreshing numba's target (_code_cache), and
numba's runtime, which numba compiles at every start, loaded from the same cache (_start_runtime).
"""

from __future__ import annotations

import functools
import hashlib
import os
import pickle
import sys
import tempfile
import threading
import time
import types
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import Any

from firmware_sim.layout import Layout

ANNOUNCE = "compiling the numerical core (first run only)..."  # a line of its own: a launcher reading lines sees it
COMPILED = "compiled the numerical core in {:.1f} s"
BLAS_MODULE = "scipy.linalg.cython_blas"  # what numba imports to ask whether BLAS is there (_load_implementations)
_DISABLE_JIT = os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0")  # numba's own switch, read as numba reads it
OPT_INLINE_THRESHOLD = 250  # LLVM's inliner threshold at numba's default optimisation level (O3)
FLATTEN_INLINE_THRESHOLD = 100_000  # a flattened kernel's: every callee, whatever its size
VECTOR_WIDTH = 4  # doubles in an AVX2 register: the width a kernel's vector_width usually asks for
RUNTIME_CACHE = "numba-runtime"  # the start of the cache file of numba's runtime's compiled functions
INDEX_LOCK = "index.lock"  # in a kernel's numba cache directory: held while its index is saved (_index_lock)
_counted: list[Any] = []  # the dispatchers of the counted kernels made so far, which a lane kernel gets copies of
_plain_blocks = 0  # plain_python() blocks open: kernels called inside one run as Python
_batch_began_s: float | None = None  # inside announcing(), once a compile was announced: when it began (perf_counter s)
_batching = False
_kept_types: set[Any] = set()  # the argument types _typing_arrays made, kept alive for numba's C dispatcher
_ABSENT_LOCK = threading.Lock()  # held by an _absent() block
_CodeCache: Any = None  # numba's FunctionCache made to load without refreshing its target (_code_cache)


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

    def __init__(self, fn: Callable, parallel: bool, counted: bool, vector_width: int, inline: bool,
                 flatten: bool) -> None:
        self.py_func, self.parallel, self.counted, self.vector_width = fn, parallel, counted, vector_width
        self.inline, self.flatten = inline, flatten
        self._dispatcher: Any = None
        self._ready: Callable = self._first_call
        self._plain: Callable | None = None
        functools.update_wrapper(self, fn)

    def _globals_named(self, kind: type) -> list[str]:
        g = self.py_func.__globals__
        return [name for name in self.py_func.__code__.co_names if isinstance(g.get(name), kind)]

    def source_files(self) -> set[str]:
        """The source files of this kernel, of every kernel it calls (directly or not) and of the rows they read,
        whatever was compiled before: a callee compiled for another kernel is numba's dispatcher in its module, not
        its Kernel, and a kernel's cache directory must not depend on what the process compiled first."""
        return _source_files(self.py_func)

    def plain(self) -> Callable:
        """The kernel's Python source as a function of its own (made once) whose callee kernels are theirs too:
        a copy of the function over a copy of its module's globals, so the module keeps its Kernels for a later
        compile and the Python path pays no wrapper per call. Globals are read when the copy is made, as numba
        reads them when it compiles."""
        if self._plain is None:
            fn = self.py_func
            g = dict(fn.__globals__)
            for name in self._globals_named(Kernel):
                g[name] = g[name].plain()
            for name in self._globals_named(_Prange):
                g[name] = range
            self._plain = types.FunctionType(fn.__code__, g, fn.__name__, fn.__defaults__, fn.__closure__)
        return self._plain

    def dispatcher(self) -> Any:
        """numba's dispatcher of this kernel (created once), with its callees compiled and linked in first."""
        if self._dispatcher is None:
            numba = _numba()

            g = self.py_func.__globals__
            files = self.source_files() | {__file__}  # this file too: it holds the compile options
            for name in self._globals_named(Kernel):
                if isinstance(g[name], Kernel):  # not yet linked by another callee that calls it too
                    g[name] = g[name].dispatcher()
            for name in self._globals_named(_Prange):
                g[name] = numba.prange
            digest = hashlib.sha256(b"".join(Path(f).read_bytes() for f in sorted(files))).hexdigest()
            numba.config.CACHE_DIR = str(cache_root() / digest[:16])  # read when the dispatcher sets up its cache
            # numba's own switch for its runtime's counts; no C-callable wrapper (ctypes, first-class functions),
            # which no caller uses and each kernel would compile
            options = {} if self.counted else {"_nrt": False}
            self._dispatcher = numba.njit(parallel=self.parallel, inline="always" if self.inline else
                                          "never", error_model="numpy", no_cfunc_wrapper=True,
                                          **options)(self.py_func)
            self._dispatcher._cache = _code_cache(self.py_func)  # numba's cache=True, loading lighter
            self._dispatcher.typeof_pyval = _typing_arrays(self._dispatcher.typeof_pyval)
            if self.counted:
                _counted.append(self._dispatcher)
            if self.vector_width:
                compile_ = _copying_callees(self._dispatcher.compile, self.py_func)
                self._dispatcher.compile = _forcing_width(compile_, self.vector_width)
            elif self.flatten:
                self._dispatcher.compile = _inlining_callees(self._dispatcher.compile)
        return self._dispatcher

    def __call__(self, *args: Any) -> Any:
        if _plain_blocks or _DISABLE_JIT:
            return _as_compiled_returns(self.plain()(*args))
        return self._ready(*args)

    @property
    def loaded(self) -> bool:
        """True once a call has compiled (or loaded from the cache) the kernel: later calls pay no pause."""
        return self._ready != self._first_call

    def _first_call(self, *args: Any) -> Any:
        self._ready = self._prepare(args)
        return self._ready(*args)

    def _prepare(self, args: tuple) -> Callable:
        """The dispatcher, compiled (or loaded from the cache) for args' types (a compile announced:
        _listen_for_compiles)."""
        fn = self.dispatcher()
        fn.compile(tuple(_arg_type(a) for a in args))
        return fn


@contextmanager
def _absent(module: str) -> Iterator[None]:
    """A block in which importing module (not imported yet) fails at once (None in sys.modules: ImportError),
    for a library that imports it only to ask whether it is there; once the block ends it imports as usual. One
    block at a time (_ABSENT_LOCK), so two threads cannot undo each other's."""
    with _ABSENT_LOCK:
        if module in sys.modules:
            yield
            return
        sys.modules[module] = None  # type: ignore[assignment]
        try:
            yield
        finally:
            if sys.modules.get(module, False) is None:
                del sys.modules[module]


def _numba() -> types.ModuleType:
    """numba, imported (once) without scipy where scipy is not imported yet: numba's import imports scipy only to
    check its version (>= 1.0; pyproject asks more), ~20 ms of every start that loads a kernel. Its compiles are
    announced from then on (_listen_for_compiles)."""
    if "numba" not in sys.modules:
        with _absent("scipy"):
            import numba
    import numba

    _listen_for_compiles(numba)
    return numba


@functools.cache  # one listener a process
def _listen_for_compiles(numba: types.ModuleType) -> None:
    """Announce the process's first compile on stderr as it begins (ANNOUNCE) and, outside announcing(), its time
    when the outermost compile ends (COMPILED). numba's compile event fires only when a signature is not in the
    cache, whichever kernel, signature or caller asks for it: a load from the cache says nothing."""

    class Announcer(numba.core.event.Listener):
        def __init__(self) -> None:
            self.depth, self.began_s, self.announced = 0, None, False

        def on_start(self, event: Any) -> None:
            global _batch_began_s
            if self.depth == 0 and not self.announced:
                self.announced = True
                self.began_s = time.perf_counter()
                print(ANNOUNCE, file=sys.stderr, flush=True)
                if _batching:
                    _batch_began_s = self.began_s
            self.depth += 1

        def on_end(self, event: Any) -> None:
            self.depth -= 1
            if self.depth == 0 and self.began_s is not None:
                if not _batching:
                    print(COMPILED.format(time.perf_counter() - self.began_s), file=sys.stderr, flush=True)
                self.began_s = None

    numba.core.event.register("numba:compile", Announcer())


def _arg_type(value: Any) -> Any:
    """numba's type of a kernel's argument, numba.typeof's; that of a plain ndarray, or of a tuple (a NamedTuple
    too) holding one, made as numba.typeof makes it but without its check for numpy.ma's masked arrays (a
    subclass, which goes to numba.typeof), whose import is ~15 ms of a start that loads a kernel from the cache."""
    import numba
    import numpy as np

    if isinstance(value, tuple):
        return numba.types.BaseTuple.from_types([_arg_type(v) for v in value], type(value))
    if type(value) is not np.ndarray:
        return numba.typeof(value)
    from numba.np.numpy_support import from_dtype, map_layout

    readonly = not value.flags.writeable
    return numba.types.Array(from_dtype(value.dtype), value.ndim, map_layout(value), readonly=readonly)


def _typing_arrays(typeof_pyval: Callable) -> Callable:
    """A dispatcher's typeof_pyval (what numba's dispatcher calls for an argument its C code cannot type: a
    tuple, the first time one of its kind comes, or a read-only array) with tuples and plain ndarrays typed by
    _arg_type; the types are kept alive, as the dispatcher keeps them while a call lasts."""
    import numba
    import numpy as np

    def typing_arrays(value: Any) -> Any:
        if not isinstance(value, tuple) and type(value) is not np.ndarray:
            return typeof_pyval(value)
        try:
            typed = _arg_type(value)
        except (ValueError, numba.core.errors.NumbaError):  # what numba cannot type: its own answer
            typed = None
        if typed is None:  # (the Python object type)
            return typeof_pyval(value)
        _kept_types.add(typed)
        return typed

    return typing_arrays


def _source_files(fn: Callable) -> set[str]:
    """fn's file, those of the kernels it calls, directly or not (every global it names that keeps a Python
    function as py_func: a Kernel, or numba's dispatcher put in its place), those of the rows (Layouts) they
    read and those declaring the NamedTuples they make (a bundle handed in as a plain tuple and made again inside,
    whose fields' order the kernel compiles in)."""
    files = {fn.__code__.co_filename}
    for name in fn.__code__.co_names:
        named = fn.__globals__.get(name)
        if isinstance(named, Layout):
            files |= named.source_files()
        elif isinstance(named, type) and issubclass(named, tuple) and hasattr(named, "_fields"):
            files.add(sys.modules[named.__module__].__file__)
        elif hasattr(named, "py_func"):
            files |= _source_files(named.py_func)
    return files


def _as_compiled_returns(value: Any) -> Any:
    """A plain kernel's result with numpy's scalars as the Python floats, ints and bools compiled code returns:
    the same values, and the caller's arithmetic on them runs at Python's float speed, not numpy scalars'."""
    if type(value) is tuple:
        return tuple(v.item() if hasattr(v, "dtype") and not v.shape else v for v in value)
    return value.item() if hasattr(value, "dtype") and not value.shape else value


@contextmanager
def plain_python() -> Iterator[None]:
    """A block in which every kernel call runs the kernel's Python source (Kernel.plain), the same numbers as
    compiled (tests/firmware/test_jit.py) at ~100x the time per call and none of the compiler's start-up;
    kernels compiled before it stay compiled for calls after it."""
    global _plain_blocks
    _plain_blocks += 1
    try:
        yield
    finally:
        _plain_blocks -= 1


def _load_implementations() -> None:
    """numba's CPU library of implementations (numba.np.arraymath and the rest), loaded once before a compile
    without scipy.linalg.

    A compile loads that library, and arraymath asks, once, whether scipy's BLAS is there
    (numba.np.linalg.ensure_blas imports scipy.linalg.cython_blas: all of scipy.linalg, numpy.testing and
    unittest, ~0.2 s and ~12 MB). No kernel calls BLAS (np.dot, @, np.linalg), so that import is made to fail at
    once while the library loads: numba then keeps its own loops for inner products. Every later import of
    scipy.linalg works as usual, and numba's linear algebra, if a kernel used it, checks for BLAS again when it
    compiles. A kernel loaded from the cache needs none of it (_code_cache).
    """
    if "numba.np.arraymath" not in sys.modules:
        with _absent(BLAS_MODULE):
            import numba.np.arraymath  # noqa: F401


@contextmanager
def _index_lock(directory: Path) -> Iterator[None]:
    """directory's INDEX_LOCK file locked (flock, exclusive) for the block: numba reads, changes and rewrites a
    kernel's index without a lock, so two processes saving two signatures of one kernel at once (two commands
    compiling on a cold cache) could each name its entry's data file the same, leaving the index's entry for one
    signature with the other's code. Where there is no fcntl (not POSIX), numba's own unlocked save."""
    try:
        import fcntl
    except ImportError:
        yield
        return
    directory.mkdir(parents=True, exist_ok=True)
    with open(directory / INDEX_LOCK, "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def _code_cache(py_func: Callable) -> Any:
    """numba's on-disk cache of py_func's compiled code, whose load sets up numba's runtime (NRT) and no more
    of the CPU target before it (the rest a load needs, numba's C helpers and parallel threads, is set up at the
    target's creation and by the entry itself); on a miss, _load_implementations before the compile.

    numba's own load first refreshes the whole target (imports and installs every registry of implementations
    and typing templates: ~0.1 s of each warm start, the most of numba's start after its import), which only a
    compile uses; a compile still refreshes it itself, so a kernel missing from the cache compiles as before. A
    save holds _index_lock.
    """
    global _CodeCache
    if _CodeCache is None:
        from numba.core.caching import FunctionCache

        class CodeCache(FunctionCache):
            def load_overload(self, sig: Any, target_context: Any) -> Any:
                _start_runtime(target_context)
                with self._guard_against_spurious_io_errors():
                    loaded = self._load_overload(sig, target_context)
                if loaded is None:  # a compile follows
                    _load_implementations()
                return loaded

            def save_overload(self, sig: Any, data: Any) -> None:
                with _index_lock(Path(self.cache_path)):
                    super().save_overload(sig, data)

        _CodeCache = CodeCache
    return _CodeCache(py_func)


def _start_runtime(ctx: Any) -> None:
    """numba's runtime (NRT) started for target context ctx, once a process, as numba's rtsys.initialize starts
    it, but with its compiled functions (reference counts and their atomics) loaded from the disk cache: numba
    compiles them through LLVM at every start, ~30 ms of each command that loads a kernel, where a load takes ~5.
    Under numba's compiler lock, which rtsys.initialize takes too, so no other thread starts it meanwhile."""
    from numba.core.compiler_lock import global_compiler_lock
    from numba.core.runtime import nrtdynmod, rtsys

    with global_compiler_lock:
        compile_ = nrtdynmod.compile_nrt_functions
        nrtdynmod.compile_nrt_functions = _cached_runtime_functions  # what rtsys.initialize calls to compile them
        try:
            rtsys.initialize(ctx)
        finally:
            nrtdynmod.compile_nrt_functions = compile_


def _cached_runtime_functions(ctx: Any) -> Any:
    """numba's library of its runtime's compiled functions for ctx: from the cache (a file named for what the
    code depends on: numba's and llvmlite's versions, the processor it is for, numba's optimisation level and
    its runtime's debugging switches; holding the code's SHA-256 before it), else compiled as numba's
    nrtdynmod.compile_nrt_functions compiles it and saved there, written whole or not at all. A file that does not
    load (absent, damaged, of another layout) is compiled again and replaced."""
    import llvmlite
    import numba
    from numba.core import config
    from numba.core.runtime import nrtdynmod

    codegen = ctx.codegen()
    key = repr((numba.__version__, llvmlite.__version__, codegen.magic_tuple(), str(config.OPT), config.DEBUG_NRT,
                config.DEBUG_NRT_STACK_LIMIT)).encode()
    path = cache_root() / f"{RUNTIME_CACHE}-{hashlib.sha256(key).hexdigest()[:16]}.pickle"
    with suppress(Exception):  # whatever the file holds, a compile below replaces it
        saved = path.read_bytes()
        digest, code = saved[:32], saved[32:]
        if hashlib.sha256(code).digest() == digest:
            return codegen.unserialize_library(pickle.loads(code))
    module, library = nrtdynmod.create_nrt_module(ctx)
    library.enable_object_caching()  # so its object code can be saved
    library.add_ir_module(module)
    library.finalize()
    code = pickle.dumps(library.serialize_using_object_code())
    part = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path.parent, prefix=f"{path.name}.", delete=False) as part:
            part.write(hashlib.sha256(code).digest() + code)
        os.replace(part.name, path)
    except OSError:  # an unwritable (or full) cache: compiled again next time
        if part is not None:
            with suppress(OSError):
                os.unlink(part.name)
    return library


@contextmanager
def announcing() -> Iterator[None]:
    """A block that loads several kernels in a row (the SITL's warm-up): a first compile announced inside it is
    reported with the time of every compile up to the block's end, the wait the user actually sees. Inside
    another such block it adds nothing: the outer one reports."""
    global _batching, _batch_began_s
    if _batching:
        yield
        return
    _batching, _batch_began_s = True, None
    try:
        yield
    finally:
        if _batch_began_s is not None:
            print(COMPILED.format(time.perf_counter() - _batch_began_s), file=sys.stderr, flush=True)
        _batching, _batch_began_s = False, None


def _copying_callees(compile_: Callable, root: Callable) -> Callable:
    """compile_ (a vector kernel's dispatcher's compile) with every counted kernel root calls, directly or not,
    copied into it while it runs.

    numba's inline option of each counted kernel's dispatcher (but those inlined anyway) is, for the compile, a
    cost model that says yes where the caller is root itself: each callee's body goes straight into it, its own
    calls copied after it, and none is first copied into another callee and that copy copied again (numba's
    inline="always", several times the front end's work). Uncounted kernels stay functions of their own, which
    LLVM inlines (uvsitl.world.sine) or drops with the branch that calls them where root never takes it
    (propulsion_step and surface_acceleration: the lanes step no T200s and keep no log), numba's front end
    spared their copies.
    """

    def into_root(expr: Any, caller: Any, callee: Any) -> bool:
        return caller.func_id.func is root

    def compile_copying(signature: tuple) -> Any:
        copied = [(d, d.targetoptions["inline"]) for d in _counted if d.targetoptions["inline"] != "always"]
        for d, _ in copied:
            d.targetoptions["inline"] = into_root
        try:
            return compile_(signature)
        finally:
            for d, inline in copied:
                d.targetoptions["inline"] = inline

    return compile_copying


def _inlining_callees(compile_: Callable) -> Callable:
    """compile_ (a flattened kernel's dispatcher's compile) with LLVM's inliner taking in every callee while it
    runs (its threshold raised from OPT_INLINE_THRESHOLD, O3's, to FLATTEN_INLINE_THRESHOLD).

    The callees are compiled apart, and at O3's threshold LLVM leaves most of them calls in the kernel's loop:
    the unpaced SITL's spans (uvsitl.sitl.fast_loop.fly_quiet) ran ~20 % slower so than with every callee
    copied in by numba, which costs several times the compile; LLVM's inlining costs a fraction of a second.
    """

    def compile_inlining(signature: tuple) -> Any:
        import llvmlite.binding as llvm

        llvm.set_option("", f"-inline-threshold={FLATTEN_INLINE_THRESHOLD}")
        try:
            return compile_(signature)
        finally:
            llvm.set_option("", f"-inline-threshold={OPT_INLINE_THRESHOLD}")

    return compile_inlining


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
    if _DISABLE_JIT:
        return
    numba = _numba()

    most = numba.config.NUMBA_NUM_THREADS
    numba.set_num_threads(most if count is None else max(1, min(count, most)))


def kernel(fn: Callable | None = None, *, parallel: bool = False, counted: bool = True, vector_width: int = 0,
           inline: bool = False, flatten: bool = False) -> Any:
    """Decorator: fn becomes a Kernel, compiled by numba (parallel: its prange loops on every core).

    counted=False compiles it without numba's reference counts: every array handed down the kernels it calls
    costs an atomic count otherwise, which in a loop over vehicles is most of the time and keeps the loop from
    vectorising. Such a kernel may not allocate (numba refuses to compile one that does); its callers allocate
    for it. vector_width: LLVM's loop vectoriser forced to that width while the kernel compiles (0: its cost
    model decides; see _forcing_width), for a kernel without reference counts (counted=False) whose loops sum
    nothing; every counted kernel it calls, directly or not, is copied into it (_copying_callees), so LLVM
    optimises and vectorises its loop as one body. inline: copied into every caller, for a helper smaller than a call (a function of
    its own called with a constant argument would compile once for each constant). flatten: LLVM inlines every
    callee into it (_inlining_callees), for a loop that is most of a command's time.
    """
    if fn is None:
        return lambda f: Kernel(f, parallel, counted, vector_width, inline, flatten)
    return Kernel(fn, parallel, counted, vector_width, inline, flatten)
