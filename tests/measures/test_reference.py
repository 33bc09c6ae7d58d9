"""Values of :func:`ftqp.jointwise` against independent references.

* g    vs MuJoCo ``qfrc_bias`` at zero velocity (after ``mj_forward``), MuJoCo ``mj_rne``
       (no acceleration term) and Pinocchio ``computeGeneralizedGravity``;
* dg   vs Pinocchio ``computeGeneralizedGravityDerivatives``;
* mii  vs the diagonal of MuJoCo's mass matrix (``mj_fullM``) minus ``dof_armature``, and
       Pinocchio's ``crba`` diagonal (Pinocchio armature zero).

The Pinocchio models are rebuilt from MuJoCo's raw model arrays (``pinocchio_ref``), and for DH
robots also straight from the DH parameters without MuJoCo (which checks ``ftqp/model/dh.py`` too);
URDF robots are also compared with Pinocchio's own URDF parser.

Error measure: err(x, ref) = max|x − ref| / max|ref| (the scale of the reference values),
tolerance 1e-9.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

import ftqp
from tests.helpers.pinocchio_ref import pinocchio_from_dh, pinocchio_from_mujoco, pinocchio_from_urdf
from tests.helpers.robots_random import (
    SHIPPED,
    random_dh_params,
    random_dh_robot,
    random_q,
    random_tree_robot,
    random_urdf_robot,
    worst_errors,
    write_dh_yaml,
)

TOL = 1e-9
N_SEEDS = 15
N_Q = 4
WORST, _record, _print_worst = worst_errors("[test_reference] worst error, max|x-ref|/max|ref|")


def rel_err(x: np.ndarray, ref: np.ndarray) -> float:
    scale = float(np.max(np.abs(ref)))
    return float(np.max(np.abs(np.asarray(x) - ref)) / max(scale, 1e-300))


def _check(name: str, x, ref) -> None:
    err = rel_err(x, ref)
    _record(name, err)
    assert err <= TOL, f"{name}: error {err:.3e} > {TOL}"


def mujoco_reference(model: mujoco.MjModel, q: np.ndarray) -> dict[str, np.ndarray]:
    """Gravity torque and mass-matrix diagonal from MuJoCo itself, on fresh MjData."""
    data = mujoco.MjData(model)
    data.qpos[:] = q
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    bias = data.qfrc_bias.copy()
    rne = np.zeros(model.nv)
    mujoco.mj_rne(model, data, 0, rne)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    return {"bias": bias, "rne": rne, "mdiag": np.diag(full).copy()}


def check_against_references(robot, q_list, dh_params: dict | None = None, urdf: str | None = None) -> None:
    model = robot.model
    pin_mj = pinocchio_from_mujoco(model)
    pin_dh = pinocchio_from_dh(dh_params) if dh_params is not None else None
    pin_urdf = pinocchio_from_urdf(urdf, robot.joint_names) if urdf is not None else None
    arm = np.array(model.dof_armature)
    for q in q_list:
        jw = ftqp.jointwise(robot, q)
        ref = mujoco_reference(model, q)
        _check("g~mj_qfrc_bias", jw.g, ref["bias"])
        _check("g~mj_rne", jw.g, ref["rne"])
        _check("mii~mj_fullM-armature", jw.mii, ref["mdiag"] - arm)
        _check("g~pin_gravity", jw.g, pin_mj.gravity(q))
        _check("dg~pin_gravity_derivatives", jw.dg, pin_mj.gravity_derivatives(q))
        _check("mii~pin_crba", jw.mii, np.diag(pin_mj.mass_matrix(q)))
        if pin_dh is not None:
            _check("g~pin_dh_gravity", jw.g, pin_dh.gravity(q))
            _check("dg~pin_dh_gravity_derivatives", jw.dg, pin_dh.gravity_derivatives(q))
            _check("mii~pin_dh_crba", jw.mii, np.diag(pin_dh.mass_matrix(q)))
        if pin_urdf is not None:
            _check("g~pin_urdf_gravity", jw.g, pin_urdf.gravity(q))
            _check("dg~pin_urdf_gravity_derivatives", jw.dg, pin_urdf.gravity_derivatives(q))
            _check("mii~pin_urdf_crba", jw.mii, np.diag(pin_urdf.mass_matrix(q)))


@pytest.mark.parametrize("seed", range(N_SEEDS))
def test_reference_random_dh(seed, tmp_path):
    rng = np.random.default_rng([10, seed])
    rr = random_dh_robot(
        rng,
        tmp_path,
        n=2 + seed % 11,
        prismatic_prob=(0.0, 0.3, 0.6)[seed % 3],
        payload=bool(seed % 2),
        armature=bool(seed % 4 == 0),
    )
    check_against_references(rr.robot, [random_q(rr.robot, rng) for _ in range(N_Q)], rr.params)


@pytest.mark.parametrize("seed", range(N_SEEDS))
def test_reference_random_tree(seed):
    rng = np.random.default_rng([11, seed])
    rr = random_tree_robot(
        rng, n=2 + (seed * 7) % 11, slide_prob=(0.0, 0.3, 0.6)[seed % 3], armature=bool(seed % 4 == 0)
    )
    check_against_references(rr.robot, [random_q(rr.robot, rng) for _ in range(N_Q)])


@pytest.mark.parametrize("seed", range(6))
def test_reference_random_urdf(seed, tmp_path):
    """Branched URDF trees (revolute, continuous, prismatic and fixed joints) loaded through
    MuJoCo's URDF importer, against Pinocchio's own URDF parser."""
    rng = np.random.default_rng([15, seed])
    rr = random_urdf_robot(rng, tmp_path, tag=str(seed), n=2 + (seed * 5) % 11)
    check_against_references(rr.robot, [random_q(rr.robot, rng) for _ in range(N_Q)], urdf=rr.xml)


def _shipped(path: Path):
    return ftqp.load_robot(path)


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_reference_shipped(path):
    robot = _shipped(path)
    rng = np.random.default_rng(12)
    qs = [np.zeros(robot.nq)] + [random_q(robot, rng) for _ in range(N_Q)]
    if path.suffix == ".yaml":
        import yaml

        params = yaml.safe_load(path.read_text())
    else:
        params = None
    if np.any(robot.model.qpos0 != 0):
        pytest.skip("joint ref != 0: the Pinocchio rebuild assumes qpos0 = 0")
    check_against_references(robot, qs, params)


# ---------------------------------------------------------------------------------------------
# motor armature is excluded from M_ii
# ---------------------------------------------------------------------------------------------


def test_armature_excluded_mjcf():
    """A tree with armature 0.01–0.5 on every joint: mii is MuJoCo's diagonal minus armature,
    and really differs from the raw diagonal by the armature."""
    rng = np.random.default_rng(13)
    rr = random_tree_robot(rng, n=8, armature=True)
    model = rr.robot.model
    assert np.all(model.dof_armature >= 0.01)
    for q in [random_q(rr.robot, rng) for _ in range(3)]:
        jw = ftqp.jointwise(rr.robot, q)
        ref = mujoco_reference(model, q)
        _check("mii~mj_fullM-armature", jw.mii, ref["mdiag"] - model.dof_armature)
        np.testing.assert_allclose(ref["mdiag"] - jw.mii, model.dof_armature, rtol=0, atol=1e-12 * ref["mdiag"].max())
        # the acceleration uses the armature-free inertia as well
        np.testing.assert_allclose(jw.a, -jw.g / jw.mii, rtol=1e-14, atol=0)


def test_armature_excluded_dh(tmp_path):
    """The DH ``armature`` key reaches MuJoCo's dof_armature and is excluded from mii."""
    rng = np.random.default_rng(14)
    params = random_dh_params(rng, n=5, armature=True)
    robot = ftqp.load_robot(write_dh_yaml(params, tmp_path / "arm.yaml"))
    arm = np.array([j["armature"] for j in params["joints"]])
    np.testing.assert_array_equal(robot.model.dof_armature, arm)
    pin_dh = pinocchio_from_dh(params)  # armature-free by construction
    for q in [random_q(robot, rng) for _ in range(3)]:
        jw = ftqp.jointwise(robot, q)
        ref = mujoco_reference(robot.model, q)
        _check("mii~mj_fullM-armature", jw.mii, ref["mdiag"] - arm)
        _check("mii~pin_dh_crba", jw.mii, np.diag(pin_dh.mass_matrix(q)))
        assert np.all(ref["mdiag"] - jw.mii > 0.009)
