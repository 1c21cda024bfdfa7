"""Joint-space paths through joint waypoints, with blended corners.

The corner-blend construction of :mod:`delta_opt.paths.blend` applied in joint space R³:
the path q(s) runs along straight joint-space lines between the waypoints, each interior
corner replaced by a tangent arc or a curvature-continuous quintic Bézier; the parameter
s is the joint-space (Euclidean) arc length [rad], so |dq/ds| = 1.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .. import _validate as V
from ..errors import DeltaOptError, ValidationError, WorkspaceError
from .base import Array, JointPath, _param
from .blend import BlendStyle, WaypointPath, _build

if TYPE_CHECKING:  # pragma: no cover
    from ..robot import DeltaRobot

__all__ = ["JointWaypointPath"]


class JointWaypointPath(JointPath):
    """A joint path q(s) through joint waypoints with blended corners.

    Parameters
    ----------
    robot : DeltaRobot
    q_points : array_like, shape (N, 3)
        Joint waypoints [rad], N ≥ 2, each inside ``robot.joint_range``, no two
        consecutive equal.
    tolerance : float, optional
        Largest joint-space distance [rad] between the path and each interior waypoint
        (ρ chosen per corner as in :func:`~delta_opt.paths.blend.waypoint_path`).
    rho : float or array_like (N − 2,), optional
        Tangent distance [rad] of each blend instead; 0 gives sharp corners (the tangent
        jumps there: a planner must stop at them).  Give exactly one of ``tolerance``
        and ``rho``.
    style : {"arc", "g2", "g2-round"}
        Tangent arcs (q'' jumps at the blend ends) or curvature-continuous blends.
    check_density : float
        Points per radian of the dense check that forward kinematics exists (no
        configuration where the forearms cannot close or are at a parallel singularity).

    Attributes
    ----------
    curve : WaypointPath
        The joint-space curve (its ``points``, ``rho``, ``deviation`` [rad], …).
    cartesian : None

    Raises
    ------
    WorkspaceError
        A waypoint outside the joint range (names index, joint and value), or a point of
        the path where FK fails (names s).
    ValidationError
        Bad shapes, NaN, duplicate consecutive points, a blend that does not fit.
    """

    def __init__(self, robot: DeltaRobot, q_points: ArrayLike, tolerance: float | None = None,
                 rho: float | ArrayLike | None = None, style: BlendStyle = "arc",
                 check_density: float = 2000.0) -> None:
        Q = V.points(q_points, "q_points")
        if Q.ndim != 2:
            raise ValidationError(f"`q_points` must have shape (N, 3), got {Q.shape}")
        lo, hi = robot.joint_range
        bad = np.argwhere((Q < lo) | (Q > hi))
        if len(bad):
            i, j = (int(v) for v in bad[0])
            raise WorkspaceError(f"`q_points`[{i}] joint {j + 1} = {Q[i, j]:.6g} rad is outside "
                                 f"the joint range [{lo:.6g}, {hi:.6g}]")
        if (tolerance is None) == (rho is None):
            raise ValidationError("give exactly one of `tolerance` and `rho`")
        if tolerance is not None:
            tol = V.finite(tolerance, "tolerance")
            if tol < 0:
                raise ValidationError(f"`tolerance` = {tol!r} must be >= 0")
            curve = _build(Q, None, tol, style, "q_points")
        else:
            curve = _build(Q, rho, None, style, "q_points")
        self.robot = robot
        self.cartesian = None
        self.curve: WaypointPath = curve
        self._check_fk(check_density)

    @classmethod
    def from_cartesian(cls, robot: DeltaRobot, points: ArrayLike,
                       **kwargs: Any) -> JointWaypointPath:
        """The joint path through IK of Cartesian waypoints (N, 3) [m] (IK errors name the
        point); ``kwargs`` as for the constructor (``tolerance`` / ``rho`` in rad)."""
        P = V.points(points, "points")
        q = robot.ik(P)
        return cls(robot, q, **kwargs)

    def _check_fk(self, density: float) -> None:
        n = max(100, int(self.length * density))
        s = np.unique(np.concatenate([np.linspace(0.0, self.length, n), self.breakpoints]))
        q = self.curve(s)
        try:
            self.robot.fk(q)
        except DeltaOptError as exc:
            # locate the first failing sample (fk raises on the whole batch)
            for i in range(len(s)):
                try:
                    self.robot.fk(q[i])
                except DeltaOptError as exc_i:
                    raise type(exc_i)(f"joint path at s = {s[i]:.6g} rad, q = "
                                      f"{np.round(q[i], 6).tolist()} rad: {exc_i}") from exc
            raise

    @property
    def length(self) -> float:
        return self.curve.length

    @property
    def breakpoints(self) -> Array:
        return self.curve.breakpoints

    @property
    def waypoints(self) -> Array:
        """Parameter values [rad] of the start, of the path point nearest each interior
        waypoint (the blend midpoint, or the corner itself when not blended) and of the end."""
        return self.curve.waypoint_parameters

    def _eval(self, s: Array, order: int) -> Array:
        return self.curve._eval(s, order)

    def derivatives(self, s: ArrayLike, order: int = 3) -> Array:
        sa, _ = _param(s, self.length)
        return self.curve.derivatives(sa, order)

    def __repr__(self) -> str:
        return (f"JointWaypointPath({len(self.curve.points)} points, style={self.curve.style!r}, "
                f"length={self.length:.6g} rad)")
