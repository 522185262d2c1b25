"""C code generation of CasADi functions, compiled once per machine and cached (no ROS imports)."""
from __future__ import annotations

import hashlib
import os
import platform
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Sequence

import casadi as ca


def cache_dir() -> Path:
    """Where compiled functions are kept: ``$XDG_CACHE_HOME/ev_climate_mpc``."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "ev_climate_mpc"


def compile_functions(functions: Sequence[ca.Function],
                      prefix: str) -> tuple[list[ca.Function], str]:
    """Compiled versions of ``functions`` and a backend description.

    The C code of all functions is generated into one file; the shared library is named by
    the SHA-256 of that code and of the machine (:func:`compile_library`), so it is compiled
    once per machine and reused by every later process; a different model gives other code,
    hence another library. Writing through a temporary file and ``rename`` keeps concurrent
    first uses safe. Any failure (no gcc, compile error, load error)
    returns the functions unchanged and says why in the description.
    """
    try:
        started = time.perf_counter()
        lib = compile_library(functions, prefix)
        compiled = [ca.external(f.name(), str(lib)) for f in functions]
        how = "cached" if time.perf_counter() - started < 0.5 else "compiled now"
        return compiled, f"compiled C ({lib.name}, {how})"
    except Exception as err:  # any failure keeps the (slower) SX path working
        return list(functions), f"SX virtual machine (compile failed: {err})"


#: Flags of the generated model code, tuned for this CPU (hence the machine in the cache
#: key). Measured per QP-data evaluation (upper / lower layer, us): -O1 258 / 42, -O3
#: 250 / 37, + -march=native 234 / 28, + -ffast-math -fno-finite-math-only 169 / 20. The
#: plans of an RTI step moved by 3e-14 (relative) against -O1, as with -march=native alone
#: (FMA contraction): identical within round-off (a test compares them with the SX virtual
#: machine). NaN/Inf keep their IEEE semantics (-fno-finite-math-only): a NaN from the
#: model must reach the QP solver and fail the solve.
CFLAGS = ("-O3", "-march=native", "-ffast-math", "-fno-finite-math-only", "-fPIC", "-shared")


def machine_key() -> str:
    """Identity of the CPU the code is compiled for: model name, flags, compiler, CFLAGS.

    A cache shared between machines (a copied home, a network file system) then never hands
    a library built for one CPU's instruction set to another.
    """
    cpu = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith(("model name", "flags", "Features", "CPU part")):
                cpu += line.split(":", 1)[-1].strip() + "\n"
                if line.startswith(("flags", "Features")):
                    break
    except OSError:
        pass
    return "\n".join([platform.machine(), cpu, os.environ.get("CC", "gcc"), " ".join(CFLAGS)])


def compile_library(functions: Sequence[ca.Function], prefix: str) -> Path:
    """Shared library with the C code of ``functions``, compiled once per code and machine.

    Named by the SHA-256 of the code and of :func:`machine_key`; raises on any failure.
    """
    gen = ca.CodeGenerator(f"{prefix}.c", {"with_header": False})
    for f in functions:
        gen.add(f)
    code = gen.dump()
    digest = hashlib.sha256((code + machine_key()).encode()).hexdigest()[:16]
    lib = cache_dir() / f"{prefix}_{digest}.so"
    if not lib.exists():
        _build_library(code, lib)
    return lib


def _build_library(code: str, lib: Path) -> None:
    """gcc ``code`` into the shared library ``lib`` (atomic: temp name, then rename)."""
    lib.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=lib.parent) as tmp:
        src, out = Path(tmp) / "f.c", Path(tmp) / lib.name
        src.write_text(code)
        subprocess.run([os.environ.get("CC", "gcc"), *CFLAGS, str(src), "-o", str(out),
                        "-lm"], check=True, capture_output=True, timeout=600)
        os.replace(out, lib)

