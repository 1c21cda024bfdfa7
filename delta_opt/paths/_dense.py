"""Private: the dense evaluation of a path trajectory (verification grids), compiled.

``verify`` evaluates a trajectory at 20 kHz: a 0.93 s motion is 18 600 samples of the
path, its IK jets and the time law.  In numpy that costs ~0.5 µs per sample (the path's
segment dispatch, ~60 temporaries of the IK jets, the law's PPoly), a certificate that
costs more than the plan it certifies on long motions (TOPP-RA on the 10-point
``waypoints`` path: 9 ms of verification against 3 ms of toppra).  ``_dense.c`` runs
the same formulas per sample, in the same order of operations, compiled without
``-ffast-math`` or contracted multiply-adds; it agrees with the numpy path to
round-off (the matrix products and sums of numpy may add in another order: checked in
the tests to 1e-11 relative) and takes a fraction of its time.

Covered: a :class:`~delta_opt.paths.base.CartesianJointPath` over a line, an arc, a
quintic Bézier blend or a composite of them, with a
:class:`~delta_opt.paths.base.PiecewiseTimeLaw`; everything else (joint-space paths,
other laws) stays in numpy, as does a sample out of reach or at a singularity (numpy
then raises the error that names it).  The library is built once with the C compiler
and cached like the CasADi functions (:mod:`delta_opt.planners._compiled`:
``DELTA_OPT_CACHE``, ``DELTA_OPT_JIT=0`` switches it off); without a compiler numpy
does all of it.
"""

from __future__ import annotations

import ctypes
import logging
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .base import CartesianJointPath, PiecewiseTimeLaw
from .geometry import _GL_NODES, _GL_WEIGHTS, Arc, CompositePath, Line, QuinticBezierBlend

if TYPE_CHECKING:
    from .base import PathTrajectory

Array = np.ndarray
_LOG = logging.getLogger("delta_opt")
_SOURCE = Path(__file__).with_name("_dense.c")
#: the loaded kernel, whether a build was tried, and why it failed
_STATE: dict[str, Any] = {"lib": None, "tried": False, "error": None}

#: the kernel's array arguments (double * and long *) are passed as addresses: a
#: ctypes pointer object costs ~16 µs to make (``data_as``), 0.6 ms per TOPP-RA plan
_D = _L = ctypes.c_void_p
#: numpy's dtype of a C long
_LONG = np.dtype(f"=i{ctypes.sizeof(ctypes.c_long)}")


def status() -> dict[str, Any]:
    """``compiled`` (verify runs the kernel) and ``fallback`` (why not, or None)."""
    from ..planners import _compiled
    if not _compiled.enabled():
        return {"compiled": False, "fallback": "switched off by DELTA_OPT_JIT"}
    return {"compiled": _STATE["lib"] is not None, "fallback": _STATE["error"]}


def _library() -> Any:
    """The loaded kernel, built on first use; None where switched off (checked at every
    call, like the CasADi functions) or where it cannot be built (tried once)."""
    from ..planners import _compiled
    if not _compiled.enabled():
        return None
    if _STATE["tried"]:
        return _STATE["lib"]
    _STATE["tried"] = True
    try:
        lib = ctypes.CDLL(str(_compiled.library(_SOURCE.read_text(), "dense")))
        f = lib.dense_eval
        f.restype = ctypes.c_long
        traj = [ctypes.c_long, _D, _D, _D, _D, _D, _L, _D, _D, ctypes.c_int,
                ctypes.c_double, ctypes.c_long, _D, _D, _L, _L, _D, _D, ctypes.c_int]
        f.argtypes = [ctypes.c_long, _D, *traj, _D]
        g = lib.dense_reduce
        g.restype = ctypes.c_long
        g.argtypes = [ctypes.c_long, _D, *traj, _D, _D, _L, _L, _L]
        lib.set_gauss.restype = None
        lib.set_gauss.argtypes = [_D, _D]
        x = np.ascontiguousarray(_GL_NODES, dtype=float)
        w = np.ascontiguousarray(_GL_WEIGHTS, dtype=float)
        lib.set_gauss(_ptr(x), _ptr(w))
    except Exception as exc:  # noqa: BLE001 - numpy computes the same
        _STATE["error"] = f"{type(exc).__name__}: {exc}"
        _LOG.info("dense trajectory evaluation runs in numpy, not compiled (%s)",
                  _STATE["error"])
        return None
    _STATE["lib"] = lib
    return lib


def _ptr(a: Array) -> int:
    """The address of a C-contiguous float64 or C-long array, for the kernel."""
    if not a.flags.c_contiguous or a.dtype not in (np.float64, _LONG):
        raise TypeError(f"the kernel needs C-contiguous float64 or long arrays, got {a.dtype}")
    return int(a.ctypes.data)


def _segment(seg: Any) -> tuple[int, list[float]] | None:
    t = type(seg)
    if t is Line:
        return 0, [*seg.start, *seg.tangent]
    if isinstance(seg, Arc) and t._fill is Arc._fill:
        return 1, [*seg.center, seg.radius, *seg._u, *seg._v]
    if t is QuinticBezierBlend:
        a = seg._a
        n = len(seg._uk) - 1
        return 2, [seg.length, float(n), *a[0].ravel(), *a[1].ravel(), *a[2].ravel(),
                   *a[3].ravel(), *seg._speed2, *seg._uk, *seg._sk, *seg._sigk]
    return None


def _pack_path(jp: Any) -> tuple[Array, ...] | None:
    """The path's segments and the robot's geometry as arrays for the kernel (cached on
    the path), or None where a segment is not covered."""
    cached: tuple[Array, ...] | None | bool = getattr(jp, "_dense_pack", False)
    if cached is not False:
        return cached  # type: ignore[return-value]
    jp._dense_pack = out = _pack(jp)
    return out


def _pack(jp: Any) -> tuple[Array, ...] | None:
    from ..kinematics.numeric import SINGULAR_TOL
    cart = jp.cartesian
    if isinstance(cart, CompositePath):
        if (type(cart)._fill is not CompositePath._fill
                or type(cart).segment_index is not CompositePath.segment_index):
            return None
        segs, off = tuple(cart.segments), np.asarray(cart.offsets, dtype=float)
    else:
        segs, off = (cart,), np.array([0.0, cart.length])
    types: list[int] = []
    starts: list[int] = []
    par: list[float] = []
    for seg in segs:
        packed = _segment(seg)
        if packed is None:
            return None
        types.append(packed[0])
        starts.append(len(par))
        par.extend(packed[1])
    g = jp.robot.geometry
    geo = np.array([g.L, g.l, g.r - g.R, SINGULAR_TOL * 2.0 * g.L * g.l,
                    *np.asarray(g.u, dtype=float).ravel()])
    return (np.ascontiguousarray(off), np.array([seg.length for seg in segs], dtype=float),
            np.array(types, dtype=_LONG), np.array(starts, dtype=_LONG),
            np.array(par, dtype=float), geo)


def _pack_law(law: PiecewiseTimeLaw) -> tuple[Array, ...]:
    cached = getattr(law, "_dense_pack", None)
    if cached is None:
        cs = [np.ascontiguousarray(pp.c, dtype=float) for pp in law._pp]
        cached = (np.ascontiguousarray(law._x, dtype=float), *cs,
                  np.array([c.shape[0] for c in cs], dtype=_LONG))
        law._dense_pack = cached  # type: ignore[attr-defined]
    return cached  # type: ignore[no-any-return]


def _arguments(traj: PathTrajectory, orders: int, bounds: tuple[Array, Array] | None,
               carry: bool) -> tuple[Any, list[Any], list[Array]] | None:
    """The kernel and the trajectory's arguments of ``dense_eval`` / ``dense_reduce``
    after the times (with the arrays they point into, kept alive by the caller), or
    None where the kernel does not cover the trajectory."""
    jp, law = traj.path, traj.law
    if (type(jp) is not CartesianJointPath or type(law) is not PiecewiseTimeLaw
            or orders not in (1, 2, 3)):        # the kernel writes q̇ at least
        return None
    lib = _library()
    if lib is None:
        return None
    path = _pack_path(jp)
    if path is None:
        return None
    tb, c0, c1, c2, c3, rows = _pack_law(law)
    K = len(tb) - 1
    if bounds is None:
        lo, hi = np.zeros(K), np.full(K, float(jp.length))
    else:
        lo, hi = (np.ascontiguousarray(b, dtype=float) for b in bounds)
    off, slen, stype, spar, par, geo = path
    keep = [tb, c0, c1, c2, c3, rows, lo, hi, *path]
    args = [len(tb), _ptr(tb), _ptr(c0), _ptr(c1), _ptr(c2), _ptr(c3), _ptr(rows),
            _ptr(lo), _ptr(hi), int(carry), float(jp.length), len(slen), _ptr(off),
            _ptr(slen), _ptr(stype), _ptr(spar), _ptr(par), _ptr(geo), int(orders)]
    return lib, args, keep


def evaluate(traj: PathTrajectory, t: Array, orders: int,
             bounds: tuple[Array, Array] | None, carry: bool) -> Array | None:
    """q … its ``orders``-th time derivative at ``t`` (orders + 1, len(t), 3), or None
    where the kernel does not cover the trajectory (numpy then evaluates it).

    ``bounds`` = (lo, hi): the path parameter of law piece j is clipped to
    [lo[j], hi[j]] (None: [0, length]); ``carry``: the position is carried back from
    the clipped parameter to the law's to first order (:class:`ToppraTrajectory`)."""
    a = _arguments(traj, orders, bounds, carry)
    if a is None:
        return None
    lib, args, _keep = a
    ta = np.ascontiguousarray(t, dtype=float)
    E = np.empty((orders + 1, len(ta), 3))
    rc = lib.dense_eval(len(ta), _ptr(ta), *args, _ptr(E))
    return E if rc == 0 else None


def reduce(traj: PathTrajectory, t: Array, orders: int, bounds: tuple[Array, Array] | None,
           carry: bool) -> tuple[Array, Array, Array, Array, Array] | None:
    """The peaks of :func:`evaluate`'s result without storing it (a verification grid
    of 20 000 samples is 1.4 MB per call, and its allocation, first touched page by
    page, cost more than the evaluation on this machine): ``(hi, lo, ihi, ilo,
    nonfinite)``, the largest and smallest value of every order and joint (orders + 1,
    3), the first index where each is reached, and per order the number of non-finite
    values (which the peaks skip).  None where :func:`evaluate` gives None."""
    a = _arguments(traj, orders, bounds, carry)
    if a is None:
        return None
    lib, args, _keep = a
    ta = np.ascontiguousarray(t, dtype=float)
    hi, lo = np.empty((orders + 1, 3)), np.empty((orders + 1, 3))
    ihi, ilo = np.empty((orders + 1, 3), dtype=_LONG), np.empty((orders + 1, 3), dtype=_LONG)
    nonfinite = np.empty(orders + 1, dtype=_LONG)
    rc = lib.dense_reduce(len(ta), _ptr(ta), *args, _ptr(hi), _ptr(lo), _ptr(ihi), _ptr(ilo),
                          _ptr(nonfinite))
    return (hi, lo, ihi, ilo, nonfinite) if rc == 0 else None
