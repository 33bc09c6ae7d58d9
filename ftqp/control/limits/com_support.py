"""``com_support``: the ground projection of the CoM after the step inside the support polygon.

The polygon is the convex hull (counter-clockwise, in the world xy plane) of given points, of
the positions of given sites at the start (e.g. the feet's corner sites: the contacts hold them
fixed), or of points given in the frames of sites or bodies (``frames={"left_sole_link":
[[x, y, z], ...]}``: p_world = x_frame + R_frame p at the start; a URDF model has no sites).
For each edge i with outward unit normal n_i and offset d_i (n_iᵀ p ≤ d_i inside), and
c⁺ = c + dt J_c,xy u the CoM after the step (first order):

    dt n_iᵀ J_c,xy u ≤ d_i − margin − n_iᵀ c          (rows of G u ≤ h)

J_c = ``mj_jacSubtreeCom`` of the root (whole model, or ``body``), in u coordinates.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ftqp.errors import InputError


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Vertices of the convex hull of 2-D points, counter-clockwise (monotone chain)."""
    pts = sorted({(float(x), float(y)) for x, y in np.asarray(points, dtype=float)})
    if len(pts) < 3:
        raise InputError("the support polygon needs at least 3 distinct points")

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    hull = np.array(lower[:-1] + upper[:-1])
    if len(hull) < 3:
        raise InputError("the support polygon's points are collinear")
    return hull


class ComSupport:
    """``com_support``: the centre of mass's ground projection inside the support polygon of
    `sites` (their positions at the start), world `points` or `frames` points, shrunk by `margin`
    (m), as inequality rows G u ≤ h of the QP (the module text); `body`: that body's subtree CoM
    (default: the whole model)."""

    def __init__(self, sites=None, points=None, margin: float = 0.0, body: str | None = None, frames=None):
        if sum(x is not None for x in (sites, points, frames)) != 1:
            raise InputError(
                "com_support: give exactly one of sites (names), points ([[x, y], ...], world) or frames "
                "({frame: [[x, y, z], ...]}, in a site's or body's frame)"
            )
        if not (np.isfinite(margin) and margin >= 0):
            raise InputError(f"com_support.margin must be a number >= 0 (m), got {margin}")
        self.sites = None if sites is None else list(sites)
        self.points = None if points is None else np.asarray(points, dtype=float)
        self.frames = None
        if frames is not None:
            self.frames = {}
            for name, pts in dict(frames).items():
                arr = np.asarray(pts, dtype=float)
                if arr.ndim != 2 or arr.shape[0] < 1 or arr.shape[1] != 3 or not np.all(np.isfinite(arr)):
                    raise InputError(f"com_support.frames.{name}: give finite points [[x, y, z], ...] (m)")
                self.frames[str(name)] = arr
        self.margin = float(margin)
        self.body_name = body
        self.rows = 0

    def bind(self, wb, dt: float) -> None:
        """Resolve the sites, frames and body on `wb` (a :class:`~ftqp.control.state.WholeBodyModel`)
        and allocate the rows; `dt`: the control period."""
        self.wb, self.dt = wb, float(dt)
        m = wb.model
        if self.sites is not None:
            self.site_ids = []
            for s in self.sites:
                i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, s)
                if i < 0:
                    raise InputError(f"com_support: no site named '{s}'")
                self.site_ids.append(i)
            self.rows = len(self.sites)  # an upper bound; the hull may have fewer vertices
        elif self.frames is not None:
            self.frame_ids = []
            for name, pts in self.frames.items():
                try:
                    obj, i = wb.frame(name)
                except InputError:
                    raise InputError(f"com_support.frames: no site or body named '{name}'") from None
                self.frame_ids.append((obj == mujoco.mjtObj.mjOBJ_SITE, i, pts))
            self.rows = sum(len(p) for p in self.frames.values())  # an upper bound, as for sites
        else:
            self.polygon(convex_hull(self.points))
        self.body = 0
        if self.body_name is not None:
            self.body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, self.body_name)
            if self.body < 0:
                raise InputError(f"com_support: no body named '{self.body_name}'")
        self.jac = np.zeros((3, wb.nv))

    def polygon(self, hull: np.ndarray) -> None:
        """Set the support polygon to a counter-clockwise convex `hull` (k × 2, m): its edges' outward
        normals and offsets."""
        self.hull = hull
        nxt = np.roll(hull, -1, axis=0)
        edge = nxt - hull
        normal = np.column_stack([edge[:, 1], -edge[:, 0]])  # outward for a counter-clockwise hull
        normal /= np.linalg.norm(normal, axis=1)[:, None]
        self.normals = normal
        self.offsets = np.einsum("ij,ij->i", normal, hull)
        self.rows = len(hull)

    def reset(self, q0) -> None:
        """Place the polygon of sites or frame points where they are at the start (``wb.data`` at q0)."""
        if self.sites is not None:
            self.polygon(convex_hull(self.wb.data.site_xpos[self.site_ids][:, :2]))
        elif self.frames is not None:
            self.polygon(convex_hull(self.frame_points()[:, :2]))

    def frame_points(self) -> np.ndarray:
        """World positions (k × 3) of the ``frames`` points at the last kinematics."""
        d = self.wb.data
        out = []
        for site, i, pts in self.frame_ids:
            x, R = (d.site_xpos[i], d.site_xmat[i]) if site else (d.xpos[i], d.xmat[i])
            out.append(x + pts @ R.reshape(3, 3).T)
        return np.vstack(out)

    def com_xy(self) -> np.ndarray:
        """The ground projection (x, y) of the CoM at the current ``wb.data``, m."""
        return self.wb.data.subtree_com[self.body][:2]

    def inside_margin(self, c_xy: np.ndarray | None = None) -> float:
        """min_i (d_i − margin − n_iᵀ c): ≥ 0 when the CoM projection is inside the shrunk polygon."""
        c = self.com_xy() if c_xy is None else c_xy
        return float(np.min(self.offsets - self.margin - self.normals @ c))

    def apply(self, G: np.ndarray, h: np.ndarray) -> None:
        """Fill the rows (in u coordinates) into G (rows × nv) and h."""
        wb = self.wb
        mujoco.mj_jacSubtreeCom(wb.model, wb.data, self.jac, self.body)
        wb.to_u_jacobian(self.jac)
        G[:] = self.dt * (self.normals @ self.jac[:2])
        h[:] = self.offsets - self.margin - self.normals @ self.com_xy()


__all__ = ["ComSupport", "convex_hull"]
