"""Every URDF of example-robot-data (the `robots` extra): each loads, or fails with a clear ftqp
error, with the compiler options MuJoCo needs; the floating-base rule classifies each one."""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET
from importlib import metadata
from pathlib import Path

import pytest

import ftqp
from ftqp.model.robot import FloatingBase
from ftqp.model.urdf import urdf_base

HAVE_ERD = any(d.metadata["Name"] == "example-robot-data" for d in metadata.distributions())
pytestmark = pytest.mark.skipif(not HAVE_ERD, reason="example-robot-data not installed (pip install '.[robots]')")

OPTIONS = {"balanceinertia": True, "boundmass": 1e-4, "boundinertia": 1e-6}

#: the URDFs (path under robots/) that describe floating-base robots: example-robot-data's own
#: loaders' free_flyer flag, except PR2 (its loader says free flyer; ftqp takes a wheeled base
#: described from base_footprint as parked, as the loader does for Tiago) and hector (a quadrotor
#: without joints, refused as such whatever its base)
FLOATING = {
    "a1_description/urdf/a1",
    "alexander_description/urdf/alexander_v1.lowerBodyOnly",
    "anymal_b_simple_description/robots/anymal",
    "anymal_b_simple_description/robots/anymal-kinova",
    "anymal_c_simple_description/urdf/anymal",
    "b1_description/urdf/b1",
    "b1_description/urdf/b1-z1",
    "bolt_description/robots/bolt",
    "borinot_description/urdf/borinot_flying_arm_2",
    "centauro_description/urdf/centauro",
    "g1_description/urdf/g1_29dof_rev_1_0",
    "g1_description/urdf/g1_29dof_with_hand_rev_1_0",
    "go1_description/urdf/go1",
    "go2_description/urdf/go2",
    "hextilt_description/urdf/hextilt_flying_arm_5",
    "human_description/robots/human",
    "hyq_description/robots/hyq_no_sensors",
    "icub_description/robots/icub",
    "icub_description/robots/icub_reduced",
    "iris_description/robots/iris",
    "iris_description/robots/iris_simple",
    "laikago_description/urdf/laikago",
    "quadruped_description/urdf/quadruped",
    "romeo_description/urdf/romeo",
    "romeo_description/urdf/romeo_laas_small",
    "romeo_description/urdf/romeo_small",
    "simple_humanoid_description/urdf/simple_humanoid",
    "simple_humanoid_description/urdf/simple_humanoid_classical",
    "solo_description/robots/solo",
    "solo_description/robots/solo12",
    "talos_data/robots/talos_full_v2",
    "talos_data/robots/talos_full_v2_box",
    "talos_data/robots/talos_reduced",
    "talos_data/robots/talos_reduced_box",
    "talos_data/robots/talos_reduced_corrected",
}
#: MuJoCo itself refuses these with OPTIONS (an inertia with a negative principal moment)
MUJOCO_REFUSES = {
    "romeo_description/urdf/romeo_laas_small",
    "tiago_description/robots/tiago",
    "tiago_description/robots/tiago_dual",
    "tiago_description/robots/tiago_no_hand",
}
#: compiled by MuJoCo, but no joint to measure
NO_JOINTS = {
    "hector_description/robots/quadrotor_base",
    "iris_description/robots/iris_simple",
    "ur_description/urdf/ur3",
}


def _urdfs() -> dict[str, Path]:
    dist = metadata.distribution("example-robot-data")
    out = {}
    for f in dist.files or []:
        if f.name.endswith(".urdf") and "/robots/" in f"/{f}":
            out[str(f).split("/robots/", 1)[1][: -len(".urdf")]] = Path(dist.locate_file(f))
    return dict(sorted(out.items()))


def test_floating_base_rule_over_example_robot_data():
    urdfs = _urdfs()
    assert len(urdfs) >= 69
    floating = {name for name, path in urdfs.items() if urdf_base(ET.parse(path).getroot())[0] == "floating"}
    assert floating == FLOATING & set(urdfs)


def test_every_example_robot_data_urdf_loads_or_fails_clearly(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its parser warnings to MUJOCO_LOG.TXT in the working folder
    loaded, refused, no_joints = [], {}, []
    for name, path in _urdfs().items():
        if name in FLOATING:
            with pytest.raises(FloatingBase, match='base="fixed"'):
                ftqp.load_robot(path, compiler=OPTIONS)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # mimic joints and tendons are tested elsewhere
                robot = ftqp.load_robot(path, compiler=OPTIONS, base="fixed" if name in FLOATING else None)
        except ftqp.ConfigError as exc:
            assert str(path) in str(exc) and "MuJoCo cannot load this model" in str(exc), str(exc)
            refused[name] = str(exc)
            continue
        except ftqp.RobotError as exc:
            assert "has no joints" in str(exc), str(exc)
            no_joints.append(name)
            continue
        assert robot.nq > 0 and robot.model.neq == 0
        loaded.append(name)
    assert set(refused) == MUJOCO_REFUSES & set(_urdfs())
    for msg in refused.values():
        assert "no option fixes" in msg  # the hint names what does and does not help
    assert set(no_joints) == NO_JOINTS & set(_urdfs())
    # example-robot-data 6.0.0: 69 URDFs, 65 compile in MuJoCo with OPTIONS, 62 of them have joints
    assert len(loaded) + len(no_joints) + len(refused) == len(_urdfs())
    if len(_urdfs()) == 69:
        assert (len(loaded), len(no_joints), len(refused)) == (62, 3, 4)
