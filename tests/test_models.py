"""The authored UR5e against Universal Robots' DH forward kinematics."""

import subprocess
import sys

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant

from drawing_drake.lab import parser_for
from drawing_drake.planning import ur5e_kinematics as kinematics
from tests.helpers import ROOT


@pytest.fixture(scope="module")
def arm():
    plant = MultibodyPlant(0.002)
    (instance,) = parser_for(plant).AddModels(
        url="package://drawing_drake/ur5e/ur5e.urdf"
    )
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base_link"))
    plant.Finalize()
    return plant, instance


def _dh_by_hand(q):
    """Standard DH written out here, independent of ur5e_kinematics."""
    d = [0.1625, 0, 0, 0.1333, 0.0997, 0.0996]
    a = [0, -0.425, -0.3922, 0, 0, 0]
    alpha = [np.pi / 2, 0, 0, np.pi / 2, -np.pi / 2, 0]
    X = np.eye(4)
    for i in range(6):
        ct, st = np.cos(q[i]), np.sin(q[i])
        ca, sa = np.cos(alpha[i]), np.sin(alpha[i])
        X = X @ np.array(
            [
                [ct, -st * ca, st * sa, a[i] * ct],
                [st, ct * ca, -ct * sa, a[i] * st],
                [0, sa, ca, d[i]],
                [0, 0, 0, 1],
            ]
        )
    return X


def test_tool0_in_base_is_the_dh_forward_kinematics(arm):
    plant, _ = arm
    context = plant.CreateDefaultContext()
    base, tool0 = plant.GetFrameByName("base"), plant.GetFrameByName("tool0")
    rng = np.random.default_rng(7)
    for _ in range(200):
        q = rng.uniform(-2 * np.pi, 2 * np.pi, 6)
        plant.SetPositions(context, q)
        X = plant.CalcRelativeTransform(context, base, tool0).GetAsMatrix4()
        assert np.max(np.abs(X[:3, 3] - _dh_by_hand(q)[:3, 3])) < 1e-9
        assert np.max(np.abs(X - kinematics.forward_kinematics(q))) < 1e-9


def test_published_zero_pose(arm):
    # At q = 0 the UR5e lies stretched along base -x: tool0 at
    # (a2 + a3, -(d4 + d6), d1 - d5) = (-0.8172, -0.2329, 0.0628) m.
    X = kinematics.forward_kinematics(np.zeros(6))
    assert X[:3, 3] == pytest.approx([-0.8172, -0.2329, 0.0628], abs=1e-12)


def test_names_limits_and_masses(arm):
    plant, instance = arm
    names = [plant.get_joint(j).name() for j in plant.GetJointIndices(instance)]
    revolute = [n for n in names if not n.endswith(("fixed_joint", "link"))]
    assert revolute == list(kinematics.JOINT_NAMES)
    for name in kinematics.JOINT_NAMES:
        joint = plant.GetJointByName(name)
        assert joint.position_upper_limits()[0] == pytest.approx(2 * np.pi)
        assert joint.velocity_upper_limits()[0] == pytest.approx(np.pi)
    masses = [
        plant.GetBodyByName(b).default_mass()
        for b in [
            "shoulder_link",
            "upper_arm_link",
            "forearm_link",
            "wrist_1_link",
            "wrist_2_link",
            "wrist_3_link",
        ]
    ]
    assert masses == pytest.approx([3.761, 8.058, 2.846, 1.37, 1.3, 0.365])
    assert plant.num_actuators() == 6


def test_committed_urdf_is_what_the_generator_writes(tmp_path):
    committed = (ROOT / "models/ur5e/ur5e.urdf").read_text()
    script = ROOT / "scripts/make_ur5e_model.py"
    code = (
        "import importlib.util, sys;"
        f"spec = importlib.util.spec_from_file_location('m', r'{script}');"
        "m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m);"
        "sys.stdout.write(m.urdf())"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    assert out.stdout == committed


def test_ik_reaches_random_poses_from_a_nearby_seed():
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = kinematics.HOME + rng.uniform(-0.5, 0.5, 6)
        target = kinematics.forward_kinematics(q)
        solution, error = kinematics.solve_ik(target, q + 0.05)
        assert error < 1e-10
        assert (
            np.max(np.abs(kinematics.forward_kinematics(solution) - target))
            < 1e-9
        )


def test_the_vectorised_kinematics_agree_with_the_scalar():
    rng = np.random.default_rng(5)
    q = kinematics.HOME + rng.uniform(-1.0, 1.0, (40, 6))
    X = kinematics.forward_kinematics_many(q)
    for k in range(len(q)):
        scalar = kinematics.forward_kinematics(q[k])
        assert np.max(np.abs(X[k] - scalar)) < 1e-15
    # From seeds 0.05 rad off, each pose reaches what the scalar IK
    # reaches from the same seed.
    seeds = q + rng.uniform(-0.05, 0.05, q.shape)
    solved, errors = kinematics.solve_ik_many(X, seeds)
    assert errors.shape == (len(q),) and np.all(errors < 1e-10)
    for k in range(len(q)):
        expected, _ = kinematics.solve_ik(X[k], seeds[k])
        assert np.max(np.abs(solved[k] - expected)) < 1e-9
