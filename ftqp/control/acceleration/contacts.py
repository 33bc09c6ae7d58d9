"""Contacts at acceleration level (issue 14 §1): a contact task as a set of points carrying 3D forces.

:class:`ContactPoints` resolves a bound :class:`~ftqp.control.tasks.contact.ContactTask` into k
points fixed in its frame (``points``, ``sites``, the lowest face of a collision box of the frame's
body, or the frame's origin for a ``position`` contact; see the task's text), the contact normal n
(the frame's z axis; a box's face normal) and μ (given, else the collision geom's sliding friction,
else MuJoCo's default 1). Each step (:meth:`update`) it gives the world points, their 3 × nv
Jacobians (``mj_jac``) and the rows of the linearised friction cone on each point's force f:

    (u_j · f) − μ cos(π/N) (n · f) ≤ 0,   u_j = cos θ_j t₁ + sin θ_j t₂,  θ_j = (2j + 1) π / N
    −n · f ≤ −f_min

an N-face pyramid inscribed in the cone ‖f_t‖ ≤ μ f_n (N = 4: |f·t₁| + |f·t₂| ≤ μ f_n, MuJoCo's
own pyramidal cone), so a force inside it is inside the true cone.
"""

from __future__ import annotations

import math

import mujoco
import numba as nb
import numpy as np

from ftqp.errors import ConfigError

_BOX = int(mujoco.mjtGeom.mjGEOM_BOX)


def _mat(quat) -> np.ndarray:
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(quat, dtype=float))
    return R.reshape(3, 3)


def collision_geoms(m: mujoco.MjModel, body: int) -> list[int]:
    """Geoms of `body` that can collide (contype or conaffinity non-zero)."""
    return [g for g in range(m.ngeom) if m.geom_bodyid[g] == body and (m.geom_contype[g] or m.geom_conaffinity[g])]


def frame_in_body(m: mujoco.MjModel, obj, i: int) -> tuple[int, np.ndarray, np.ndarray]:
    """(body, position, rotation) of a site or body frame in its body."""
    if obj == mujoco.mjtObj.mjOBJ_SITE:
        return int(m.site_bodyid[i]), np.array(m.site_pos[i], dtype=float), _mat(m.site_quat[i])
    return int(i), np.zeros(3), np.eye(3)


def box_sole(m: mujoco.MjModel, g: int, pf: np.ndarray, Rf: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The 4 corners (frame coordinates) of the face of box geom `g` lowest along the frame's −z,
    and the contact normal (frame coordinates: into the body, the face's inward normal)."""
    A = Rf.T @ _mat(m.geom_quat[g])  # box axes in the frame
    c = Rf.T @ (np.array(m.geom_pos[g]) - pf)
    size = np.array(m.geom_size[g])
    i = int(np.argmax(np.abs(A[2])))
    s = 1.0 if A[2, i] > 0 else -1.0
    centre = c - s * size[i] * A[:, i]
    j, k = [a for a in range(3) if a != i]
    pts = [centre + sj * size[j] * A[:, j] + sk * size[k] * A[:, k] for sj, sk in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    return np.array(pts), s * A[:, i]


@nb.njit(cache=True, nogil=True)
def _frame_points(local, mat, pos, normal_local, world, n, t1, t2):
    """world = local Rᵀ + pos, n = R n_local, t₁ = the unit part of x (or y, when n is near x)
    orthogonal to n, t₂ = n × t₁ (R = mat, row-major 3 × 3)."""
    for i in range(local.shape[0]):
        for a in range(3):
            world[i, a] = (
                local[i, 0] * mat[3 * a] + local[i, 1] * mat[3 * a + 1] + local[i, 2] * mat[3 * a + 2]
            ) + pos[a]
    for a in range(3):
        n[a] = mat[3 * a] * normal_local[0] + mat[3 * a + 1] * normal_local[1] + mat[3 * a + 2] * normal_local[2]
    ax = 0 if abs(n[0]) < 0.9 else 1
    dot = n[ax]
    for a in range(3):
        t1[a] = (1.0 if a == ax else 0.0) - dot * n[a]
    nrm = math.sqrt(t1[0] * t1[0] + t1[1] * t1[1] + t1[2] * t1[2])
    for a in range(3):
        t1[a] = t1[a] / nrm
    t2[0] = n[1] * t1[2] - n[2] * t1[1]
    t2[1] = n[2] * t1[0] - n[0] * t1[2]
    t2[2] = n[0] * t1[1] - n[1] * t1[0]


class ContactPoints:
    """The points, normal, μ and friction rows of one bound contact task (see the module text)."""

    def __init__(self, task, wb):
        m = wb.model
        self.task = task
        self.name = task.name
        point = task.point
        body, pf, Rf = frame_in_body(m, point.obj, point.id)
        self.body = body
        normal = np.array([0.0, 0.0, 1.0])
        geoms = collision_geoms(m, body)
        mu_geom = None
        if task.points is not None:
            local = np.array(task.points, dtype=float)
            self.source = "points"
        elif task.sites is not None:
            local = []
            for s in task.sites:
                sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, s)
                if sid < 0:
                    raise ConfigError(f"contact '{self.name}': no site named '{s}'", field=f"{self.name}.sites")
                if int(m.site_bodyid[sid]) != body:
                    raise ConfigError(
                        f"contact '{self.name}': site '{s}' is not on the body of frame '{task.frame}'",
                        field=f"{self.name}.sites",
                    )
                local.append(Rf.T @ (np.array(m.site_pos[sid]) - pf))
            local = np.array(local)
            self.source = "sites"
        else:
            boxes = [g for g in geoms if int(m.geom_type[g]) == _BOX]
            if task.has_rot and boxes:
                local, normal = box_sole(m, boxes[0], pf, Rf)
                mu_geom = float(m.geom_friction[boxes[0], 0])
                self.source = "box"
            elif not task.has_rot:
                local = np.zeros((1, 3))
                self.source = "origin"
            else:
                raise ConfigError(
                    f"contact '{self.name}' (6D, frame '{task.frame}') has no points: give points ([[x, y, z], ...] "
                    "in the frame), sites, or a collision box on the frame's body",
                    field=f"{self.name}.points",
                )
        if mu_geom is None and geoms:
            mu_geom = float(m.geom_friction[geoms[0], 0])
        if task.mu is not None:
            self.mu, self.mu_source = task.mu, "given"
        elif mu_geom is not None and mu_geom > 0:
            self.mu, self.mu_source = mu_geom, "geom"
        else:
            self.mu, self.mu_source = 1.0, "mujoco_default"
        self.local = np.ascontiguousarray(local, dtype=float)
        self.normal_local = normal / np.linalg.norm(normal)
        self.k = len(self.local)
        self.f_min = task.f_min
        self.faces = task.faces
        nf = self.faces
        th = (2.0 * np.arange(nf) + 1.0) * math.pi / nf
        self._cs = np.column_stack([np.cos(th), np.sin(th)])
        self._mu_c = self.mu * math.cos(math.pi / nf)
        #: rows of the friction cone per point: faces + the least normal force
        self.rows_per_point = nf + 1
        self.world = np.zeros((self.k, 3))
        self.jac = np.zeros((3 * self.k, wb.nv))
        self.n = np.zeros(3)
        self.t1 = np.zeros(3)
        self.t2 = np.zeros(3)
        self._m, self._d = m, wb.data
        self._views()

    def _views(self) -> None:
        #: per point: (its 3 rows of jac, its world position), views for mj_jac
        self._rows = [(self.jac[3 * i : 3 * i + 3], self.world[i]) for i in range(self.k)]

    def __getstate__(self):
        state = self.__dict__.copy()
        state.pop("_d", None)
        state.pop("_rows", None)
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._d = self.task.wb.data
        self._views()

    def update(self) -> None:
        """World points, normal, tangents and point Jacobians at the current kinematics."""
        p = self.task.point
        _frame_points(self.local, p.mat, p.pos, self.normal_local, self.world, self.n, self.t1, self.t2)
        m, d, b, jac = self._m, self._d, self.body, mujoco.mj_jac
        for jr, wr in self._rows:
            jac(m, d, jr, None, wr, b)

    def cone_rows(self, G: np.ndarray, h: np.ndarray) -> None:
        """The cone rows on the k stacked forces: G (k·(faces+1) × 3k, zero on entry: only the
        block diagonal is written), h (k·(faces+1))."""
        from ftqp.control.acceleration.assembly import cone_into

        cone_into(G, h, 0, 0, self.k, self._cs, self._mu_c, self.n, self.t1, self.t2, self.f_min)

    def normal_forces(self, f: np.ndarray) -> np.ndarray:
        """n · f per point of stacked forces f (3k)."""
        return f.reshape(self.k, 3) @ self.n

    def tangential_ratio(self, f: np.ndarray) -> np.ndarray:
        """‖f_t‖ / f_n per point (inf where f_n ≤ 0)."""
        F = f.reshape(self.k, 3)
        fn = F @ self.n
        ft = np.linalg.norm(F - fn[:, None] * self.n, axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(fn > 0, ft / fn, np.inf)


__all__ = ["ContactPoints", "box_sole", "collision_geoms", "frame_in_body"]
