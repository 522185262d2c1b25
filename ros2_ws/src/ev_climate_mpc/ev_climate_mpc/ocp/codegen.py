"""C code generation of CasADi functions, compiled once per machine and cached (no ROS imports)."""
from __future__ import annotations

import hashlib
import os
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
    the SHA-256 of that code, so it is compiled once per machine (seconds with ``-O1``)
    and reused by every later process; a different model gives other code, hence another
    library. Writing through a temporary file and ``rename``
    keeps concurrent first uses safe. Any failure (no gcc, compile error, load error)
    returns the functions unchanged and says why in the description.
    """
    try:
        gen = ca.CodeGenerator(f"{prefix}.c", {"with_header": False})
        for f in functions:
            gen.add(f)
        code = gen.dump()
        digest = hashlib.sha256(code.encode()).hexdigest()[:16]
        lib = cache_dir() / f"{prefix}_{digest}.so"
        started = time.perf_counter()
        if not lib.exists():
            _build_library(code, lib)
        compiled = [ca.external(f.name(), str(lib)) for f in functions]
        how = "cached" if time.perf_counter() - started < 0.5 else "compiled now"
        return compiled, f"compiled C ({lib.name}, {how})"
    except Exception as err:  # any failure keeps the (slower) SX path working
        return list(functions), f"SX virtual machine (compile failed: {err})"


def _build_library(code: str, lib: Path) -> None:
    """gcc ``code`` into the shared library ``lib`` (atomic: temp name, then rename)."""
    lib.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=lib.parent) as tmp:
        src, out = Path(tmp) / "f.c", Path(tmp) / lib.name
        src.write_text(code)
        subprocess.run([os.environ.get("CC", "gcc"), "-O1", "-fPIC", "-shared", str(src),
                        "-o", str(out), "-lm"], check=True, capture_output=True, timeout=300)
        os.replace(out, lib)

