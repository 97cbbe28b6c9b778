"""The SO-101's model file against the published URDF: PyBullet's own forward kinematics of the URDF's chain
(the file beside the model, meshes left out) is the independent reference for fk and ik."""

import math

import numpy as np
import pytest

from armbt import kinematics as K
from armbt.errors import ArmbtError
from armbt.model import ARMS_DIR, ArmModel

SO = ArmModel.named("so101")
#: model angle = sign x URDF angle (the servo section's signs; the model takes the seed's)
SIGNS = np.array([-1.0, 1.0, -1.0, -1.0, -1.0])


@pytest.fixture(scope="module")
def urdf_fk():
    """q (model angles) -> the URDF gripper_frame_link's pose in the model's frame, by PyBullet."""
    pybullet = pytest.importorskip("pybullet")
    client = pybullet.connect(pybullet.DIRECT)
    robot = pybullet.loadURDF(str(ARMS_DIR / "so101.urdf"), useFixedBase=True, physicsClientId=client)
    joints = {pybullet.getJointInfo(robot, j, physicsClientId=client)[1].decode(): j
              for j in range(pybullet.getNumJoints(robot, physicsClientId=client))}
    frame = joints["gripper_frame_joint"]
    pan = np.array(pybullet.getLinkState(robot, joints["shoulder_pan"], physicsClientId=client)[4])

    def seed(v):  # a URDF vector (a, b, c) is (-b, a, c) in the seed's frame
        return np.array([-v[1], v[0], v[2]])

    def pose(q):
        for name, angle in zip(SO.joint_names, SIGNS * np.asarray(q)):
            pybullet.resetJointState(robot, joints[name], float(angle), physicsClientId=client)
        state = pybullet.getLinkState(robot, frame, computeForwardKinematics=True, physicsClientId=client)
        R = np.array(pybullet.getMatrixFromQuaternion(state[5])).reshape(3, 3)
        T = np.eye(4)
        # the URDF frame's x is the jaws' closing axis (the model's x), its z the approach (the model's y)
        T[:3, 0], T[:3, 1] = seed(R[:, 0]), seed(R[:, 2])
        T[:3, 2] = np.cross(T[:3, 0], T[:3, 1])
        T[:3, 3] = seed(np.array(state[4]) - np.array([pan[0], pan[1], 0.0]))
        return T

    yield pose
    pybullet.disconnect(client)


def test_fk_matches_the_urdf_chain(urdf_fk):
    rng = np.random.default_rng(7)
    Q = rng.uniform(SO.joint_limits[:, 0], SO.joint_limits[:, 1], (60, SO.n))
    for q in np.vstack([np.zeros(SO.n), Q]):
        ours, theirs = K.fk(SO, q), urdf_fk(q)
        # the model idealises the URDF's axes (its pi/2 is 1.5708): micrometres, microradians
        assert np.abs(ours[:3, 3] - theirs[:3, 3]).max() < 2e-5
        assert np.abs(ours[:3, :3] - theirs[:3, :3]).max() < 2e-4


def test_ik_reaches_desk_targets_as_the_urdf_sees_them(urdf_fk):
    # a top grasp on the SO-101's board and a level reach: every valid candidate puts the URDF's gripper
    # frame on the target with the asked-for pitch
    for target, psi in (((0.05, 0.20, 0.02), -math.pi / 2), ((-0.12, 0.15, 0.05), -math.pi / 2),
                        ((0.0, 0.30, 0.10), 0.0)):
        sols = K.ik(SO, target, [psi], block_yaw=0.3 if psi < 0 else None)
        assert sols.valid.any(), target
        for q in sols.q[sols.valid]:
            T = urdf_fk(q)
            assert np.abs(T[:3, 3] - target).max() < 5e-5
            assert K.approach_pitch(T) == pytest.approx(psi, abs=1e-3)
        if psi < 0:  # a vertical grasp turns the jaws' closing axis square to the block (mod 90 deg)
            x = urdf_fk(K.choose(sols))[:3, 0]
            assert K.fold_angle(math.atan2(x[1], x[0]) - 0.3, K.CUBE_SYMMETRY) == pytest.approx(0.0, abs=1e-3)


def test_the_so101_carries_its_data():
    assert (SO.n, SO.ik_solver, SO.pitch_joints, SO.roll, SO.gripper_jaws) == (5, "numeric", (1, 2, 3), 4, 1)
    assert SO.joint_names == ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll")
    assert all(SO.within_limits(SO.pose(name)) for name in ("home", "sleep", "park", "upright"))
    # a one-jaw gripper holds a block's centre half its width off the gripper point, toward the moving jaw
    assert SO.grasp_offset(0.038) == pytest.approx(-0.019) and ArmModel.rx200().grasp_offset(0.038) == 0.0
    assert math.degrees(SO.roll_zero) == pytest.approx(92.79, abs=0.01)


def test_an_so101_file_without_a_joint_says_which(tmp_path):
    data = SO.to_dict()
    data["joint_names"] = data["joint_names"][:4]
    with pytest.raises(ArmbtError, match=r"arm\.yaml: .*4 joint names for 5 joints"):
        ArmModel.from_dict(data, "arm.yaml")


def test_a_repeated_numeric_ik_question_gets_the_same_answer_and_owns_it():
    model = ArmModel.named("so101")  # a model of its own: nothing asked of it yet
    target = (0.03, 0.2, 0.05)
    first = K.ik(model, target, block_yaw=0.3)
    solved = K.ik_numeric(model, np.array([target]), None, block_yaw=0.3)
    for field, fresh in zip(first, solved):
        np.testing.assert_array_equal(field, fresh[0])
    first.q[:] = 9.0  # a caller that edits its answer does not edit the next one
    again = K.ik(model, np.array(target), block_yaw=np.float64(0.3))
    for field, fresh in zip(again, solved):
        np.testing.assert_array_equal(field, fresh[0])
    other = K.ik(model, target, block_yaw=0.31)
    assert not np.array_equal(other.q, again.q)


@pytest.mark.parametrize("aim", [{"block_yaw": 0.4, "yaw_symmetry": 2 * math.pi}, {"roll": -0.7}])
def test_numeric_ik_of_many_points_answers_each_as_it_would_alone(aim):
    # a straight line's points are solved in one batch: each must be the very answer ik() gives that point
    psi = -math.pi / 2 if "block_yaw" in aim else -1.0
    points = np.array([0.02, 0.16, 0.02]) + np.linspace(0.0, 1.0, 25)[:, None] * np.array([0.06, 0.08, 0.09])
    batch = K.ik_numeric(SO, points, [psi], **aim)
    assert batch.reachable.any()
    for k, p in enumerate(points):
        alone = K.ik(ArmModel.named("so101"), p, [psi], **aim)
        for field, one in zip(batch, alone):
            np.testing.assert_array_equal(field[k], one)
