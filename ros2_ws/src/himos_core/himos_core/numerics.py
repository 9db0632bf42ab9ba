"""The numerics mode: which machine code the CPU-dispatching libraries run (issue 34).

A HIMoS mission is chaotic: a last-bit difference in the first local solve grows into another
mission (measured: 10 against 112 targets on the demo mission, an AVX2 against an AVX-512 CPU).
Besides the code, the parameters and the seed, the bits depend on choices three libraries make
from the CPU they find when they load:

* **numpy** dispatches exp, log, reductions and sorts to AVX-512 loops where the CPU has them
  (``__cpu_dispatch__``: X86_V3, X86_V4, AVX512_ICL, AVX512_SPR in numpy 2.5);
* **OpenBLAS** (numpy's and scipy's copies are DYNAMIC_ARCH builds) picks a kernel family and its
  blocking per CPU model (Haswell, SkylakeX, Cooperlake, Zen...); casadi's own copy, which IPOPT
  and MUMPS use, is built for one core (CORE2) and needs no pin, but is reported;
* **numba** compiles for the host CPU's name and features (AVX-512 code on AVX-512 hosts).

``portable`` (the default of every mission: ``himos run``, ``bench``, ``tune``, ``mission``, the
nodes and the tests) pins all three to x86-64-v3 (AVX2 + FMA; Intel Haswell 2013 and AMD Zen 2017
and later), so every such machine flies the same bits.  ``native`` lets each library choose (the
libraries' defaults); runs then repeat only on the same CPU model.  Select it with
``HIMOS_NUMERICS=native`` or ``--numerics native``.  On aarch64 (the Jetson) or an x86-64 CPU
without AVX2 there is nothing to pin to: ``portable`` falls back to ``native`` and says so, and
such a machine cannot match x86-64-v3 bit for bit.

The variables are read by each library when it loads, so :func:`apply` runs when ``himos_core``
is imported, before numpy.  The fourth source, numba's ``fastmath``, is a property of the code: no
flown kernel uses it (tests read the kernels' own ``targetoptions``).
"""
from __future__ import annotations

import os
import platform
import sys

MODES = ("portable", "native")
ENV_KEY = "HIMOS_NUMERICS"
DEFAULT_MODE = "portable"

#: numpy 2.5's dispatch targets above X86_V3 (numpy ignores names a CPU lacks).
NUMPY_ABOVE_V3 = ("X86_V4", "AVX512_ICL", "AVX512_SPR")
#: The OpenBLAS kernel family of x86-64-v3 (OpenBLAS maps Zen to it as well).
OPENBLAS_CORE = "Haswell"
NUMBA_CPU = "x86-64-v3"
#: LLVM's x86-64-v3 feature set, spelled out: numba adds the *host's* features unless
#: NUMBA_CPU_FEATURES is set, and on an AVX-512 host those would include avx512f.
NUMBA_FEATURES = ",".join("+" + f for f in (
    "64bit", "cmov", "cx8", "fxsr", "mmx", "sse", "sse2",                           # x86-64
    "cx16", "sahf", "popcnt", "sse3", "sse4.1", "sse4.2", "ssse3", "crc32",          # v2
    "avx", "avx2", "bmi", "bmi2", "f16c", "fma", "lzcnt", "movbe", "xsave"))       # v3
#: CPU flags (as /proc/cpuinfo names them) that x86-64-v3 code needs.
V3_FLAGS = ("avx", "avx2", "fma", "bmi1", "bmi2", "f16c", "movbe", "abm")

PORTABLE_ENV = {
    "NPY_DISABLE_CPU_FEATURES": " ".join(NUMPY_ABOVE_V3),
    "OPENBLAS_CORETYPE": OPENBLAS_CORE,
    "NUMBA_CPU_NAME": NUMBA_CPU,
    "NUMBA_CPU_FEATURES": NUMBA_FEATURES,
}


class NumericsError(ValueError):
    """A wrong numerics mode name (one line)."""


def requested(env: dict | None = None) -> str:
    """The mode asked for: ``HIMOS_NUMERICS`` (default ``portable``)."""
    env = os.environ if env is None else env
    mode = (env.get(ENV_KEY) or DEFAULT_MODE).strip().lower()
    if mode not in MODES:
        raise NumericsError(f"{ENV_KEY} must be one of {', '.join(MODES)}, got '{env.get(ENV_KEY)}'")
    return mode


def cpu_flags() -> set[str]:
    """The CPU's feature flags as Linux names them (empty where /proc/cpuinfo is absent)."""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("flags"):
                    return set(line.split(":", 1)[1].split())
    except OSError:
        pass
    return set()


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def portable_unavailable() -> str | None:
    """Why this machine cannot run portable numerics, or None if it can."""
    machine = platform.machine().lower()
    if machine not in ("x86_64", "amd64"):
        return f"portable numerics pin x86-64-v3 code; this is {platform.machine()}"
    flags = cpu_flags()
    missing = [f for f in V3_FLAGS if f not in flags]
    if flags and missing:
        return f"portable numerics need an x86-64-v3 CPU; this one lacks {', '.join(missing)}"
    return None


def effective(env: dict | None = None) -> str:
    """The mode a process started with ``env`` runs in (portable falls back where unavailable)."""
    mode = requested(env)
    return "native" if mode == "portable" and portable_unavailable() else mode


def apply(env: dict | None = None, mode: str | None = None) -> str:
    """Set ``env`` (default: os.environ) for ``mode`` (default: :func:`requested`); return the
    mode in force.  Portable sets the pins (a user's own value of a pinned variable is
    overridden: the mode is the contract).  Native removes pins equal to ours, which a portable
    parent process passed down, and keeps a user's own choices.  Children inherit the result."""
    env = os.environ if env is None else env
    if mode is not None:
        if mode not in MODES:
            raise NumericsError(f"numerics must be one of {', '.join(MODES)}, got '{mode}'")
        env[ENV_KEY] = mode
    mode = effective(env)
    for key, value in PORTABLE_ENV.items():
        if mode == "portable":
            env[key] = value
        elif env.get(key) == value:
            del env[key]
    return mode


def select_from_argv(argv: list[str]) -> str | None:
    """Apply ``--numerics MODE`` (or ``--numerics=MODE``) from a command line before numpy loads;
    return the mode named there, or None.  Raises :class:`NumericsError` for a bad name, and
    ``RuntimeError`` if numpy is already loaded with other settings (then the flag cannot work)."""
    mode = None
    for i, arg in enumerate(argv):
        if arg == "--numerics" and i + 1 < len(argv):
            mode = argv[i + 1]
        elif arg.startswith("--numerics="):
            mode = arg.split("=", 1)[1]
    if mode is None:
        return None
    before = {k: os.environ.get(k) for k in PORTABLE_ENV}
    apply(mode=mode)
    if "numpy" in sys.modules and any(os.environ.get(k) != v for k, v in before.items()):
        raise RuntimeError(f"--numerics {mode}: numpy is already loaded; set {ENV_KEY}={mode} in the environment instead")
    return mode


def add_argument(parser) -> None:
    """``--numerics {portable,native}`` on a sub-command (applied by :func:`select_from_argv`
    in ``himos``'s main, before numpy loads; here for ``--help`` and the choices)."""
    parser.add_argument("--numerics", choices=MODES, default=None,
                        help=f"floating point: 'portable' (default; the same bits on every x86-64 CPU with "
                             f"AVX2) or 'native' (each library picks its fastest code for this CPU; runs repeat "
                             f"only on this CPU model); also {ENV_KEY}")


# ------------------------------------------------------------------------------------------
# What is in force (imports the libraries; for records, `himos doctor` and tests)
# ------------------------------------------------------------------------------------------
def _casadi_openblas() -> list[dict]:
    """casadi's OpenBLAS (IPOPT, MUMPS), which threadpoolctl does not recognise: queried directly
    once loaded (it loads with the IPOPT plugin)."""
    import ctypes

    out = []
    try:
        with open("/proc/self/maps") as fh:
            paths = sorted({line.split()[-1] for line in fh if "libcasadi-tp-openblas" in line})
    except OSError:
        return out
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
            lib.openblas_get_corename.restype = ctypes.c_char_p
            lib.openblas_get_config.restype = ctypes.c_char_p
            lib.openblas_get_num_threads.restype = ctypes.c_int
            entry = {"copy": "casadi", "file": os.path.basename(path),
                     "version": lib.openblas_get_config().decode().split()[1],
                     "core": lib.openblas_get_corename().decode(),
                     "threads": int(lib.openblas_get_num_threads()), "dynamic_arch": False}
            # A one-core build still sizes its GEMM blocks from the L2 cache it finds; recorded
            # (not pinned: no variable sets it) so that two runs that differ can say whether it did.
            try:
                lib.get_L2_size.restype = ctypes.c_int
                entry["l2_kb"] = int(lib.get_L2_size())
                entry["dgemm_pqr"] = [int(ctypes.c_long.in_dll(lib, n).value) for n in ("dgemm_p", "dgemm_q", "dgemm_r")]
            except (AttributeError, ValueError):
                pass
            out.append(entry)
        except (OSError, AttributeError, IndexError):
            continue
    return out


def load_blas_copies() -> None:
    """Load every BLAS a mission uses: numpy's, scipy's (scipy.linalg) and casadi's (the IPOPT plugin)."""
    import casadi
    import numpy  # noqa: F401
    import scipy.linalg  # noqa: F401

    x = casadi.SX.sym("x")
    casadi.nlpsol("numerics_probe", "ipopt", {"x": x, "f": x * x},
                  {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes"})


def blas_copies() -> list[dict]:
    """Each OpenBLAS loaded in this process: which copy, its version, core type and threads."""
    out = []
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        threadpool_info = lambda: []  # noqa: E731
    for info in threadpool_info():
        if info.get("internal_api") != "openblas":
            continue
        path = info.get("filepath", "")
        copy = "numpy" if "numpy" in path else "scipy" if "scipy" in path else os.path.basename(path)
        out.append({"copy": copy, "file": os.path.basename(path), "version": info.get("version"),
                    "core": info.get("architecture"), "threads": info.get("num_threads"), "dynamic_arch": True})
    return out + _casadi_openblas()


def _versions() -> dict:
    from importlib import metadata

    out = {"python": platform.python_version()}
    for dist in ("numpy", "scipy", "casadi", "numba", "llvmlite", "ortools", "threadpoolctl"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    libc, version = platform.libc_ver()
    out[libc or "libc"] = version or None
    return out


def state(load_all: bool = False) -> dict:
    """What decides this process's floating point: the mode asked for and in force, the CPU, the
    SIMD features numpy found and uses, each BLAS copy's core type, numba's target, the library
    versions, and every way the process departs from the mode (``problems``, empty when in force).
    ``load_all`` first loads every BLAS copy a mission uses."""
    if load_all:
        load_blas_copies()
    import numpy
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

    flags = cpu_flags()
    mode_requested, mode = requested(), effective()
    uses = [f for f in __cpu_dispatch__ if __cpu_features__.get(f)]
    cpu_has = {"avx2": "avx2" in flags, "fma": "fma" in flags, "avx512f": "avx512f" in flags}
    numba_info = None
    if "numba" in sys.modules or load_all:
        import llvmlite.binding as ll
        from numba.core import config

        numba_info = {"cpu_name": config.CPU_NAME or ll.get_host_cpu_name(),
                      "features": "pinned x86-64-v3" if config.CPU_FEATURES == NUMBA_FEATURES
                      else "host" if config.CPU_FEATURES is None else config.CPU_FEATURES,
                      "host_cpu": ll.get_host_cpu_name()}
    blas = blas_copies()
    problems = []
    if mode == "portable":
        problems += [f"{k}={os.environ.get(k)!r}, portable needs {v!r}" for k, v in PORTABLE_ENV.items()
                     if os.environ.get(k) != v]
        problems += [f"numpy dispatches to {f} (loaded before the pins were set)" for f in uses if f in NUMPY_ABOVE_V3]
        problems += [f"{b['copy']} OpenBLAS runs the {b['core']} kernels, portable needs {OPENBLAS_CORE}"
                     for b in blas if b["dynamic_arch"] and str(b["core"]).lower() != OPENBLAS_CORE.lower()]
        if numba_info and numba_info["cpu_name"] != NUMBA_CPU:
            problems.append(f"numba compiles for {numba_info['cpu_name']}, portable needs {NUMBA_CPU}")
    return {
        "mode": mode,
        "requested": mode_requested,
        "fallback": portable_unavailable() if mode_requested == "portable" else None,
        "cpu": {"model": cpu_model(), "machine": platform.machine(), **cpu_has},
        "numpy": {"version": numpy.__version__, "baseline": list(numpy._core._multiarray_umath.__cpu_baseline__),
                  "found": [f for f in __cpu_dispatch__ if f in _found_dispatch(flags)],
                  "uses": uses},
        "blas": blas,
        "numba": numba_info,
        "versions": _versions(),
        "problems": problems,
    }


def _found_dispatch(flags: set[str]) -> set[str]:
    """numpy's dispatch targets this CPU has, from the CPU's flags (numpy's own table shows only
    what is enabled, i.e. after the pins)."""
    found = set()
    if all(f in flags for f in V3_FLAGS):
        found.add("X86_V3")
        if all(f in flags for f in ("avx512f", "avx512cd", "avx512bw", "avx512dq", "avx512vl")):
            found.add("X86_V4")
            if all(f in flags for f in ("avx512_vbmi2", "avx512_bitalg", "avx512_vpopcntdq", "gfni", "vaes")):
                found.add("AVX512_ICL")
                if "avx512_fp16" in flags:
                    found.add("AVX512_SPR")
    return found


def summary(st: dict) -> str:
    """One line: ``numerics portable: numpy uses X86_V3 (found X86_V3), OpenBLAS numpy Haswell, ...``."""
    blas = ", ".join(f"{b['copy']} {b['core']}" for b in st["blas"]) or "not loaded"
    nb = st["numba"]["cpu_name"] if st["numba"] else "not loaded"
    head = f"numerics {st['mode']}" + (f" (portable unavailable: {st['fallback']})" if st["fallback"] else "")
    line = (f"{head}: numpy uses {'/'.join(st['numpy']['uses']) or 'baseline'} "
            f"(CPU has {'/'.join(st['numpy']['found']) or 'baseline only'}), OpenBLAS {blas}, numba {nb}; "
            f"{st['cpu']['model']}")
    if st["problems"]:
        line += " - NOT IN FORCE: " + "; ".join(st["problems"])
    return line
