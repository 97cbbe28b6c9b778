"""Arms as data: the n-joint model, joint_frames (the one FK chain), the numeric IK, the second arm."""

import json
import math
import platform
from pathlib import Path

import numpy as np
import pytest

from armbt import kinematics as K
from armbt.errors import ArmbtError
from armbt.model import ArmModel, shipped_arms

RX = ArmModel.rx200()
WX = ArmModel.named("wx250s")


def _uniform(model, n, seed):
    return np.random.default_rng(seed).uniform(model.joint_limits[:, 0], model.joint_limits[:, 1], (n, model.n))


@pytest.mark.parametrize("model", [RX, WX], ids=lambda m: m.name)
def test_joint_frames_end_at_fk_and_batch_over_any_leading_shape(model):
    Q = _uniform(model, 60, 1)
    F = K.joint_frames(model, Q.reshape(3, 20, model.n))
    assert F.shape == (3, 20, model.n + 1, 4, 4)
    F = F.reshape(60, model.n + 1, 4, 4)
    for q, frames in zip(Q, F):
        assert np.abs(frames[-1] - K.fk_poe(model, q)).max() < 1e-12
        assert np.abs(frames[-1] - K.fk(model, q)).max() < 1e-12
    # each joint's frame sits on its own axis, moved by the joints before it only: turning joint j
    # alone leaves frame j's origin where it was
    q = Q[0].copy()
    for j in range(model.n):
        bumped = q.copy()
        bumped[j] += 0.7
        assert np.allclose(K.joint_frames(model, bumped)[j, :3, 3], K.joint_frames(model, q)[j, :3, 3], atol=1e-12)


def test_joint_frames_refuse_the_wrong_joint_count():
    with pytest.raises(ArmbtError, match="6 values"):
        K.joint_frames(WX, np.zeros(5))


def test_rx200_fk_and_ik_are_bit_identical_to_the_pinned_digests():
    # the digests pin the closed-form five-joint kinematics (tests/kinematics/data): the same numbers, to the
    # bit, keep every evaluation figure of the RX200 the same
    from golden_kinematics import digests

    pinned = json.loads((Path(__file__).parent / "data" / "rx200_digests.json").read_text())
    here = {"numpy": np.__version__, "machine": platform.machine(), "python": platform.python_version()}
    if here != pinned["_platform"]:
        pytest.skip(f"digests pinned on {pinned['_platform']}; libm/numpy round differently on {here}")
    # numpy picks SIMD kernels by CPU at run time; where they round differently, the closed-form
    # kinematics' digests on such a CPU are pinned too
    from numpy._core._multiarray_umath import __cpu_features__

    expected = dict(pinned)
    for feature, variant in pinned.get("_by_cpu_feature", {}).items():
        if __cpu_features__.get(feature):
            expected.update(variant)
    now = digests()
    assert {k: now[k] for k in now} == {k: expected[k] for k in now}


def test_numeric_ik_gives_the_geometric_candidates_on_the_rx200():
    numeric = RX.replace(ik_solver="numeric")
    P = K.fk_batch(RX, _uniform(RX, 150, 2))[:, :3, 3]
    P[:15] *= 2.5  # out of reach
    for p in P:
        for kw in ({"block_yaw": 0.3}, {"roll": -0.4}, {"psis": [-1.2, 0.3, 2.0]}):
            g, n = K.ik(RX, p, **kw), K.ik(numeric, p, **kw)
            assert np.array_equal(g.reachable, n.reachable), (p, kw)
            assert np.array_equal(g.within_limits[g.reachable], n.within_limits[n.reachable])
            assert np.array_equal(g.elbow_up, n.elbow_up) and np.array_equal(g.flipped, n.flipped)
            if g.reachable.any():
                assert np.abs(K.wrap_angle(g.q[g.reachable] - n.q[n.reachable])).max() < 1e-9


def test_elbow_up_is_the_geometric_solvers_label():
    P = K.fk_batch(RX, _uniform(RX, 80, 3))[:, :3, 3]
    for p in P:
        s = K.ik(RX, p)
        assert np.array_equal(K.elbow_up(RX, s.q[s.reachable]), s.elbow_up[s.reachable])


def _planar_poses(n, seed):
    """Random WidowX poses with the forearm roll straight: the poses the IK's psi/roll targets describe."""
    Q = _uniform(WX, n, seed)
    Q[:, 3] = 0.0
    return Q


def test_numeric_ik_round_trip_on_random_reachable_poses_of_the_widowx():
    solved = 0
    for q in _planar_poses(300, 4):
        T = K.fk(WX, q)
        sols = K.ik_pose(WX, T)
        assert sols.q.shape == (4, 6)
        for k in np.flatnonzero(sols.reachable):  # every candidate found reaches the pose exactly
            T2 = K.fk(WX, sols.q[k])
            assert np.linalg.norm(T2[:3, 3] - T[:3, 3]) < 1e-9
            assert np.abs(T2[:3, :3] - T[:3, :3]).max() < 1e-9
        # the pose came from joint angles inside the limits: some candidate is valid, and it is q's own
        # (front or over-the-top, elbow up or down) or one that reaches the same pose
        assert sols.valid.any(), q
        solved += 1
    assert solved == 300


def test_numeric_ik_keeps_the_preference_semantics_on_the_widowx():
    target = [0.1, 0.3, 0.1]
    sols = K.ik(WX, target, [-math.pi / 2, -math.pi / 3])
    assert sols.psi.tolist() == [-math.pi / 2] * 4 + [-math.pi / 3] * 4
    assert sols.elbow_up.tolist() == [True, False, True, False] * 2
    assert sols.flipped.tolist() == [False, False, True, True] * 2
    q = K.choose(sols)
    assert np.allclose(q, sols.q[0])  # vertical, front, elbow up: the first choice
    assert K.elbow_up(WX, q) and abs(q[3]) < 1e-9  # the forearm roll stays straight
    T = K.fk(WX, q)
    assert np.allclose(T[:3, 3], target, atol=1e-9)
    assert K.approach_pitch(T) == pytest.approx(-math.pi / 2, abs=1e-9)
    with pytest.raises(Exception, match="out of the arm's reach"):
        K.choose(K.ik(WX, [0.0, 0.9, 0.1]), [0.0, 0.9, 0.1])


def test_numeric_ik_folds_the_block_yaw_into_the_wrist_roll():
    # a vertical grasp of a cube turned 20 deg: the finger axis lies at the cube's yaw modulo 90 deg
    target = np.array([-0.12, 0.26, 0.03])
    q = K.choose(K.ik(WX, target, [-math.pi / 2], block_yaw=math.radians(20)))
    R = K.fk(WX, q)[:3, :3]
    finger_yaw = math.degrees(math.atan2(R[1, 0], R[0, 0]))
    assert (finger_yaw - 20.0 + 45.0) % 90.0 == pytest.approx(45.0, abs=1e-6)


def test_batched_numeric_ik_matches_one_target_at_a_time():
    P = K.fk_batch(WX, _planar_poses(40, 5))[:, :3, 3]
    B = K.ik_batch(WX, P, block_yaw=0.2)
    for i, p in enumerate(P):
        s = K.ik(WX, p, block_yaw=0.2)
        assert np.array_equal(B.reachable[i], s.reachable)
        assert np.abs(K.wrap_angle(B.q[i][s.reachable] - s.q[s.reachable])).max(initial=0.0) < 1e-9


def test_ik_each_gives_every_target_the_answer_it_gets_alone_to_the_bit():
    so101 = ArmModel.named("so101")
    rng = np.random.default_rng(3)
    P = np.column_stack([rng.uniform(-0.25, 0.25, 30), rng.uniform(-0.05, 0.35, 30), rng.uniform(-0.02, 0.15, 30)])
    for psi, roll in ((-math.pi / 2, None), (-1.3, 0.0), (0.0, 0.0)):
        alone = [K.ik(so101.replace(), p, [psi], roll=roll) for p in P]  # a fresh model: no stored answers
        model = so101.replace()
        K.ik(model, P[4], [psi], roll=roll)  # one answer stored before: the rest are solved as one batch
        for together in (K.ik_each(model, P, [psi], roll=roll), K.ik_each(model, P, [psi], roll=roll)):
            assert len(together) == len(P)
            for a, b in zip(alone, together):
                assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert K.ik_each(so101, np.zeros((0, 3)), [0.0]) == []
    # one roll per target: each gets what it gets asked alone with its roll
    rolls = rng.uniform(-1.5, 1.5, len(P))
    alone = [K.ik(so101.replace(), p, [-1.3], roll=r) for p, r in zip(P, rolls)]
    for a, b in zip(alone, K.ik_each(so101.replace(), P, [-1.3], roll=rolls)):
        assert all(np.array_equal(x, y) for x, y in zip(a, b))
    with pytest.raises(ValueError):
        K.ik_each(so101, P, [-1.3], roll=rolls[:3])
    # a geometric arm asks one target at a time, as ik
    sols = K.ik_each(RX, P[:3], [-math.pi / 2])
    assert all(np.array_equal(s.q, K.ik(RX, p, [-math.pi / 2]).q) for s, p in zip(sols, P[:3]))


def test_a_model_cannot_change_so_no_cache_goes_stale():
    with pytest.raises(ValueError):
        RX.joint_limits[2, 1] = 0.0  # read-only arrays
    with pytest.raises(AttributeError):
        RX.joint_limits = np.zeros((5, 2))  # frozen
    target = [0.1, 0.3, 0.1]
    assert K.ik(RX, target, [-math.pi / 3]).within_limits[0]  # fills RX's caches
    limits = RX.joint_limits.copy()
    limits[2] = [-0.2, -0.1]  # no elbow-up solution inside these
    narrow = RX.replace(joint_limits=limits)
    assert not K.ik(narrow, target, [-math.pi / 3]).within_limits[0]
    assert K.ik(RX, target, [-math.pi / 3]).within_limits[0]


def test_a_model_survives_pickling_bit_for_bit():
    import copy
    import pickle

    for model in (RX, WX):
        for again in (pickle.loads(pickle.dumps(model)), copy.deepcopy(model)):
            assert all(np.array_equal(getattr(again, k), getattr(model, k))
                       for k in ("M", "S", "joint_limits", "joint_points", "velocity_limits", "torque_limits"))
            assert again.named_poses == model.named_poses and again.ik_solver == model.ik_solver
            assert np.array_equal(K.ik(again, [0.1, 0.3, 0.1]).q, K.ik(model, [0.1, 0.3, 0.1]).q)


def test_shipped_arms_carry_their_data():
    assert shipped_arms() == ["rx200", "so101", "wx250s"]
    assert (RX.n, RX.ik_solver, RX.pitch_joints, RX.roll) == (5, "geometric", (1, 2, 3), 4)
    assert (WX.n, WX.ik_solver, WX.pitch_joints, WX.roll) == (6, "numeric", (1, 2, 4), 5)
    for model in (RX, WX):
        assert set(model.named_poses) >= {"home", "sleep", "park", "upright"}
        assert all(model.within_limits(model.pose(name)) for name in model.named_poses)
    # docs/domain.md's vendor M, turned into the seed's frame: the gripper 458 mm ahead, 361 mm up
    assert np.allclose(K.fk(WX, np.zeros(6))[:3, 3], [0.0, 0.458325, 0.36065])
    # the seed's signs: a positive elbow raises the forearm on both arms
    for model in (RX, WX):
        q = np.zeros(model.n)
        q[model.elbow] = 0.3
        assert K.fk(model, q)[2, 3] > K.fk(model, np.zeros(model.n))[2, 3] + 0.05


def test_a_bad_model_file_says_what_is_wrong(tmp_path):
    data = WX.to_dict()
    data["joint_names"] = data["joint_names"][:5]
    with pytest.raises(ArmbtError, match="5 joint names for 6 joints"):
        ArmModel.from_dict(data, "arm.yaml")
    data = WX.to_dict()
    data["joint_points"][2] = [0.0, 0.06, 0.30]
    with pytest.raises(ArmbtError, match="off its axis"):
        ArmModel.from_dict(data, "arm.yaml")
    data = WX.to_dict()
    data["ik_solver"] = "geometric"
    with pytest.raises(ArmbtError, match="ik_lengths"):
        ArmModel.from_dict(data, "arm.yaml")
    with pytest.raises(ArmbtError, match="unknown arm 'ur5'"):
        ArmModel.named("ur5")
    path = tmp_path / "wx.yaml"
    WX.save(path)
    again = ArmModel.named(str(path))
    assert np.array_equal(again.S, WX.S) and again.named_poses == WX.named_poses and again.links == WX.links
