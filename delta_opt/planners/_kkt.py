"""Private: the sparse LDLᵀ of ``_kkt.c`` as IPOPT's linear solver for the casadi-jerk NLP.

IPOPT spends most of a casadi-jerk iteration in its linear solver.  With MUMPS that was
~9 ms per factorization and ~2.5 ms per back-solve on the seed ``waypoints`` arc path
at N = 896 (a KKT matrix of 20 658 rows and 91 820 entries), for a factor L that has
only ~73 000 nonzeros under a minimum-degree order: MUMPS's multifrontal machinery,
not arithmetic, was the cost.  ``_kkt.c`` factorizes the same matrices in ~1.3 ms and
solves in ~0.3 ms (see its header for the method).  IPOPT loads it through its
documented ``hsllib`` option with ``linear_solver=ma27``, whose calling convention the
library implements (it is not HSL's MA27).  The library is built and cached like the
compiled NLP functions (:mod:`._compiled`); without a C compiler, or with
``DELTA_OPT_JIT=0`` or ``DELTA_OPT_KKT=mumps``, IPOPT uses MUMPS as before.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path
from typing import Any

from . import _compiled

_LOG = logging.getLogger("delta_opt")
_SOURCE = Path(__file__).with_name("_kkt.c")
_STATE: dict[str, Any] = {"library": None, "reason": None}

#: IPOPT's options for MUMPS, the fallback (and the solver where the library is not built)
MUMPS: dict[str, Any] = {"ipopt.linear_solver": "mumps"}


def status() -> dict[str, Any]:
    """``library`` (path of the loaded LDLᵀ library, or None) and ``reason`` (why IPOPT
    uses MUMPS instead, or None)."""
    return dict(_STATE)


def library() -> Path | None:
    """Path of the compiled library (built on first use), or None where it is switched
    off or cannot be built (the reason is logged once)."""
    if _STATE["library"] is not None or _STATE["reason"] is not None:
        return _STATE["library"]
    choice = os.environ.get("DELTA_OPT_KKT", "ldl").strip().lower()
    if choice == "mumps":
        _off("DELTA_OPT_KKT=mumps", logging.INFO)
        return None
    if not _compiled.enabled():
        _off("switched off by DELTA_OPT_JIT", logging.INFO)
        return None
    try:
        lib = _compiled.library(_SOURCE.read_text(), "delta_opt_kkt")
    except (OSError, _compiled.CompileError) as exc:
        _off(f"{type(exc).__name__}: {exc}", logging.WARNING)
        return None
    _STATE["library"] = lib
    return lib


def ipopt_options() -> dict[str, Any]:
    """IPOPT's linear-solver options: the LDLᵀ library where it is built, else MUMPS."""
    lib = library()
    if lib is None:
        return dict(MUMPS)
    return {"ipopt.linear_solver": "ma27", "ipopt.hsllib": str(lib),
            # IPOPT would scale MA27's matrices with HSL's MC19, which the library lacks;
            # the NLP is scaled already (variables by the warm start, rows by the limits)
            "ipopt.linear_system_scaling": "none",
            # no extra room on top of the storage the library asks for (it asks again,
            # INFO(1) = -3 or -4, where a factor needs more)
            "ipopt.ma27_la_init_factor": 1.0, "ipopt.ma27_liw_init_factor": 1.0}


def _off(reason: str, level: int) -> None:
    _STATE["reason"] = reason
    _LOG.log(level, "casadi-jerk: IPOPT uses MUMPS, not delta_opt's sparse LDL^T (%s)",
             reason)
