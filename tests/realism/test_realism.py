"""Realism profiles, the twin's joint errors, arm calibration, and the goal check that keeps a tree honest."""

from __future__ import annotations

import math

import numpy as np
import pytest

from armbt.calibration.arm import CalibratedArm
from armbt.calibration.data import ArmCalibration
from armbt.calibration.fit import fit
from armbt.calibration.sag import holding_torques, predicted_marker
from armbt.drivers.sim.realism import HARSH, TYPICAL, get_profile, load_profile
from armbt.errors import ArmbtError
from armbt.events import in_place, plan_slot
from armbt.events.event4 import DEFAULT_STACKS
from armbt.kinematics import fk
from armbt.model import ArmModel
from armbt.trials.evaluation import aggregate


# -- profiles ----------------------------------------------------------------------------------
def test_profile_file_errors_name_file_line_and_the_key(tmp_path):
    bad = tmp_path / "p.yaml"
    bad.write_text("joints:\n  offset_deg: 1.0\n  sag: 8\n")
    with pytest.raises(ArmbtError, match=r"p\.yaml:3:3: unknown 'joints' key 'sag' \(did you mean 'sag_mm'\?\)"):
        load_profile(bad)
    bad.write_text("camera:\n  depth_noise_mm: -3\n")
    with pytest.raises(ArmbtError, match=r"p\.yaml:2:19: .*cannot be negative"):
        load_profile(bad)
    bad.write_text("lens:\n  fx: 1\n")
    with pytest.raises(ArmbtError, match=r"p\.yaml:1:1: unknown realism section 'lens'"):
        load_profile(bad)
    with pytest.raises(ArmbtError, match="unknown realism profile 'typcal'"):
        get_profile("typcal")


def test_a_file_profile_keeps_what_it_sets_and_zero_elsewhere(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("joints: {offset_deg: 1.5}\ncamera: {intrinsics_error: 0.01}\n")
    prof = load_profile(f)
    assert prof.joints.offset_deg == 1.5 and prof.joints.sag_mm == 0.0
    assert prof.camera.intrinsics_error == 0.01 and not prof.is_ideal
    assert get_profile("ideal").is_ideal


def test_harsh_is_about_twice_typical():
    for section in ("joints", "camera", "blocks"):
        for key, value in TYPICAL.as_dict()[section].items():
            assert HARSH.as_dict()[section][key] == pytest.approx(2 * value), (section, key)


def test_draws_come_from_the_seed():
    a, b, c = TYPICAL.draw(7, 5), TYPICAL.draw(7, 5), TYPICAL.draw(8, 5)
    assert np.array_equal(a.joint_offsets, b.joint_offsets) and np.array_equal(a.focal_scale, b.focal_scale)
    assert not np.array_equal(a.joint_offsets, c.joint_offsets)
    assert np.all(np.abs(np.degrees(a.joint_offsets)) <= TYPICAL.joints.offset_deg)
    assert np.all(np.abs(a.focal_scale - 1) <= TYPICAL.camera.intrinsics_error)


# -- arm calibration (pure functions) --------------------------------------------------------
MODEL = ArmModel.rx200()


def _poses(n=30, seed=0):
    rng = np.random.default_rng(seed)
    lo, hi = MODEL.joint_limits[:, 0] * 0.5, MODEL.joint_limits[:, 1] * 0.5
    return rng.uniform(lo, hi, size=(n, 5))


def test_fit_recovers_offsets_eta_and_marker_from_noisy_observations():
    offsets = np.radians([0.8, -0.6, 0.9, -1.1, 0.0])
    marker = np.array([0.002, -0.038, 0.030])  # at the gripper top's height, off the guess along it
    q = _poses()
    rng = np.random.default_rng(1)
    seen = predicted_marker(MODEL, q, offsets, 0.006, marker) + rng.normal(0, 0.0002, (len(q), 3))
    cal = fit(MODEL, q, seen, (0.0, -0.040, 0.030))
    assert np.max(np.abs(np.degrees(cal.offsets[:4] - offsets[:4]))) < 0.1
    assert cal.compliance == pytest.approx(0.006, rel=0.1)
    assert np.linalg.norm(cal.marker_offset - marker) < 0.0005
    assert cal.residual_rms < 0.0004


def _procedure_poses():
    """The joint angles the calibration procedure visits (its targets, solved on the nominal model)."""
    from armbt.calibration.procedure import calibration_targets, pose_for

    poses = [pose_for(MODEL, position, pitch) for position, pitch in calibration_targets()]
    return np.array([q for q in poses if q is not None])


def test_the_wrist_offset_is_recovered_at_the_procedures_own_poses():
    """At the procedure's poses (the gripper level or pitched up, wrist rotate barely moving) a wrist-angle
    offset is almost a rotation of the marker's lever about the wrist axis -- which a marker stuck elsewhere on
    the gripper would also give. The marker's height above the fingers is the gripper's geometry, so only its
    place along the top is fitted; then 0.5 mm of observation noise and gear play leave the wrist offset within
    0.25 deg (with the height fitted as well, the same observations left it 0.52 deg off)."""
    q = _procedure_poses()
    errors = []
    for seed in range(10):
        rng = np.random.default_rng(seed)
        offsets = np.zeros(5)
        offsets[:4] = np.radians(rng.uniform(-1.0, 1.0, 4))
        marker = np.array([rng.uniform(-0.003, 0.003), -0.040 + rng.uniform(-0.003, 0.003), 0.030])
        seen = predicted_marker(MODEL, q, offsets, 0.02, marker) + rng.normal(0, 0.0005, (len(q), 3))
        q_read = q + np.radians(rng.uniform(-0.12, 0.12, q.shape))  # gear play: the encoders' view of the pose
        cal = fit(MODEL, q_read, seen, (0.0, -0.040, 0.030))
        errors.append(np.degrees(cal.offsets[:4] - offsets[:4]))
    errors = np.abs(np.array(errors))
    assert errors[:, 3].max() < 0.25, errors[:, 3].round(3)
    assert errors[:, :3].max() < 0.15, errors.round(3)


def test_the_fit_takes_a_cameras_lean_out_of_the_offsets():
    """A principal point a few pixels off leaves the board right (the tag pose absorbs it) and moves a point
    sideways by its height x 3.3 mm/m: the fit finds that lean beside the offsets, which stay within 0.05 deg
    (fitted without it, the same observations moved them by more)."""
    from armbt.calibration.fit import observed_marker

    q = _procedure_poses()
    offsets = np.radians([0.5, -0.7, 0.6, 0.9, 0.0])
    marker = np.array([0.002, -0.042, 0.030])
    lean = np.array([0.0025, -0.003])
    rng = np.random.default_rng(3)
    truth = observed_marker(predicted_marker(MODEL, q, offsets, 0.006, marker), lean)
    seen = truth + rng.normal(0, 0.0001, (len(q), 3))
    cal = fit(MODEL, q, seen, (0.0, -0.040, 0.030))
    assert np.abs(np.degrees(cal.offsets[:4] - offsets[:4])).max() < 0.05
    assert cal.camera_lean == pytest.approx(lean, abs=0.0005)
    # the lean moves points by their height: none on the board, 0.3 mm at 0.1 m
    assert np.allclose(observed_marker(np.array([[0.1, 0.2, 0.0]]), lean), [[0.1, 0.2, 0.0]])
    assert np.allclose(observed_marker(np.array([[0.1, 0.2, 0.1]]), lean), [[0.10025, 0.1997, 0.1]])


def test_fit_drops_a_mis_detection():
    q = _poses()
    seen = predicted_marker(MODEL, q, np.zeros(5), 0.0, np.array([0.0, -0.04, 0.03]))
    seen[3] += [0.03, 0.0, 0.0]  # one observation 30 mm off: a reflection taken for the marker
    cal = fit(MODEL, q, seen, (0.0, -0.040, 0.030))
    assert cal.poses == len(q) - 1
    assert np.max(np.abs(np.degrees(cal.offsets))) < 0.01


def test_holding_torques_match_the_twins_physics():
    """The point-mass gravity model against PyBullet's inverse dynamics of the twin's URDF (its boxes carry
    the same masses): within 20 % at every pitch joint over poses spread through the workspace."""
    from armbt.drivers.sim import open_sim
    from armbt.drivers.sim.arm import JointErrorModel
    from armbt.drivers.sim.realism import TYPICAL

    backend = open_sim(None, 0, camera=False)
    try:
        physics = JointErrorModel(backend.world, TYPICAL.draw(0, 5))
        for q in _poses(8, seed=3):
            ours, theirs = holding_torques(MODEL, q), physics.holding_torque(q)
            for j in (1, 2, 3):
                assert ours[j] == pytest.approx(theirs[j], rel=0.2, abs=0.03), (q, j)  # 0.03: 6 % of full reach
    finally:
        backend.close()


class _Recorder:
    def __init__(self, model):
        self.model, self.q, self.sent = model, np.zeros(5), None

    def joint_positions(self):
        return self.q

    def execute(self, trajectory):
        self.sent = trajectory


def test_calibrated_arm_reports_and_commands_through_the_calibration():
    from armbt.drivers.base import JointTrajectory

    inner = _Recorder(MODEL)
    cal = ArmCalibration(offsets=np.radians([1.0, -0.5, 0.5, 0.2, 0.0]), compliance=0.006)
    arm = CalibratedArm(inner, cal)
    inner.q = np.array([0.2, 0.5, 0.6, -0.3, 0.1])
    seen = arm.joint_positions()
    arm.execute(JointTrajectory([0.0], [seen]))
    assert np.allclose(inner.sent.positions[0], inner.q, atol=2e-5)  # commanding what it reports: no motion
    really = predicted_marker(MODEL, inner.q[None], cal.offsets, cal.compliance, np.zeros(3))[0]
    assert np.linalg.norm(fk(MODEL, seen)[:3, 3] - really) < 1e-4  # where the error model puts the gripper
    # the wrapped arm's own board check sees the pose through the calibration, not the nominal FK
    assert inner.calibrated is not None and np.allclose(inner.calibrated(inner.q), seen)


def test_a_whole_trajectory_is_commanded_through_the_calibration_sample_by_sample():
    """The batched conversion (every sample of a trajectory at once) against the arm's report of each sample:
    commanding the encoder angles sent must put the arm, as reported, on the planned model angles."""
    from armbt.drivers.base import JointTrajectory

    inner = _Recorder(MODEL)
    cal = ArmCalibration(offsets=np.radians([1.0, -0.5, 0.5, 0.2, 0.0]), compliance=0.006)
    arm = CalibratedArm(inner, cal)
    planned = _poses(12, seed=7)
    arm.execute(JointTrajectory(np.arange(12) * 0.1, planned))
    assert inner.sent.positions.shape == planned.shape
    for q_sent, q_planned in zip(inner.sent.positions, planned):
        inner.q = q_sent
        assert np.allclose(arm.joint_positions(), q_planned, atol=2e-5)
    torques = holding_torques(MODEL, planned)
    assert torques.shape == planned.shape
    assert np.allclose(torques[5], holding_torques(MODEL, planned[5]), atol=1e-12)


def test_a_calibrated_arm_plans_within_the_limits_its_servos_enforce():
    """The servos' limits hold for encoder angles: in the calibrated model's angles they move by the offsets (and
    the pitch joints lose room for the sag). A pose at the calibrated model's limit is inside the encoder's."""
    inner = _Recorder(MODEL)
    cal = ArmCalibration(offsets=np.radians([-0.02, 0.3, -0.4, 0.5, 0.0]), compliance=0.006)
    arm = CalibratedArm(inner, cal)
    lo, hi = MODEL.joint_limits[:, 0], MODEL.joint_limits[:, 1]
    assert arm.model.joint_limits[0, 0] == pytest.approx(lo[0] + math.radians(0.02))  # the waist at -180 deg + 0.02
    for side, limits in ((0, arm.model.joint_limits[:, 0]), (1, arm.model.joint_limits[:, 1])):
        for j in range(5):  # each joint at its calibrated limit, the others at zero
            probe = np.zeros(5)
            probe[j] = limits[j]
            sent = arm._to_encoder(probe)
            assert lo[j] - 1e-9 <= sent[j] <= hi[j] + 1e-9, (side, j, sent[j])
    # ... where the sag is largest too: the arm stretched out level, each pitch joint at its limit in turn
    from armbt.kinematics import stretched_level

    stretched = stretched_level(MODEL)
    for j in (1, 2, 3):
        for limits in (arm.model.joint_limits[:, 0], arm.model.joint_limits[:, 1]):
            probe = stretched.copy()
            probe[j] = limits[j]
            sent = arm._to_encoder(probe)
            assert lo[j] - 1e-9 <= sent[j] <= hi[j] + 1e-9, (j, sent[j])
    # and each joint loses only the room its own load needs: the wrist, which holds the gripper alone, keeps its
    # range to within 0.1 deg (one bound for every joint, the shoulder's, would take 0.7 deg off it)
    assert arm.model.joint_limits[3, 0] < lo[3] - math.radians(0.5) + math.radians(0.1)  # offset +0.5 deg


def test_calibration_file_round_trip_and_bad_file(tmp_path):
    cal = ArmCalibration(offsets=np.radians([1.0, -0.5, 0.5, 0.2, 0.0]), compliance=0.006)
    path = tmp_path / "arm.yaml"
    cal.save(path)
    back = ArmCalibration.load(path, 5)
    assert np.allclose(back.offsets, cal.offsets, atol=1e-6) and back.compliance == pytest.approx(0.006)
    path.write_text("joint_offsets_deg: [1, 2]\n")
    with pytest.raises(ArmbtError, match="5 numbers"):
        ArmCalibration.load(path, 5)


# -- one definition of "in place" for trees and the scorer ------------------------------------
def _block(x, y, z_top, edge=0.038, colour="red", level=0):
    return {"colour": colour, "size": "large" if edge > 0.03 else "small", "position": [x, y, z_top],
            "yaw": 0.0, "level": level}


def test_a_layer_that_slid_off_its_support_is_misplaced_like_the_scorer_says():
    from armbt.trials.scoring import score

    spot = DEFAULT_STACKS["large"][0] if isinstance(DEFAULT_STACKS["large"][0], (list, tuple)) \
        else DEFAULT_STACKS["large"]
    x, y = float(spot[0]), float(spot[1])
    blocks = [_block(x, y, 0.038), _block(x + 0.0192, y, 0.076, colour="orange", level=1)]
    # 19.2 mm off: within a 20 mm spot tolerance, beyond the scorer's stacking tolerance
    assert in_place(blocks, 0, {"rainbow_stacks": {}})
    assert not in_place(blocks, 1, {"rainbow_stacks": {}})
    result = score("event4", blocks, blocks)
    assert [e.points for e in result.breakdown][1] == 0
    blocks[1]["position"][0] = x + 0.005
    assert in_place(blocks, 1, {"rainbow_stacks": {}})


def test_a_stack_top_seen_alone_must_be_over_the_spot():
    x, y = (float(v) for v in np.ravel(DEFAULT_STACKS["large"])[:2])
    near = [_block(x + 0.010, y, 0.114, colour="yellow", level=2)]  # the blocks below are hidden from the camera
    far = [_block(x + 0.018, y, 0.114, colour="yellow", level=2)]
    assert in_place(near, 0, {"rainbow_stacks": {}})
    assert not in_place(far, 0, {"rainbow_stacks": {}})


# -- no silent success -------------------------------------------------------------------------
def test_eval_counts_false_successes():
    base = {"robot_seconds": 1.0, "wall_seconds": 1.0, "failures": [], "score": 0, "max_score": 90, "seed": 0}
    results = [dict(base, status="SUCCESS", success=False, goal_met=False),
               dict(base, status="SUCCESS", success=True, goal_met=True, score=90),
               dict(base, status="FAILURE", success=False, goal_met=False)]
    assert aggregate(results)["false_successes"] == 1


def test_a_block_leaning_on_another_is_not_sorted_for_the_tree_nor_the_scorer():
    from armbt.trials.scoring import score

    flat = _block(0.20, -0.10, 0.038)
    leaning = _block(0.25, -0.10, 0.049)  # its top 11 mm high: resting on an edge, not on the board
    assert in_place([flat, leaning], 0, {"by_size": {}})
    assert not in_place([flat, leaning], 1, {"by_size": {}})
    assert [e.points for e in score("event1", [flat, leaning], [flat, leaning]).breakdown] == [30, 0]


def test_the_next_layer_goes_on_the_block_that_is_there_not_on_the_spot():
    """12 mm off its tag, the top block takes the next layer on itself, pulled at most 4 mm towards the tag
    (aiming at the tag would hit it; following the top alone lets release offsets add up)."""

    x, y = 0.25, -0.025  # tag 2
    below = dict(_block(x + 0.012, y + 0.001, 0.025, edge=0.025, colour="green"), size="small")
    new = dict(_block(0.0, 0.25, 0.025, edge=0.025, colour="blue"), size="small")
    slot = plan_slot(new, {"stack_on_tags": {"tags": [2]}}, [below, new])
    top, spot, at = np.array([x + 0.012, y + 0.001]), np.array([x, y]), np.array(slot.position[:2])
    assert np.linalg.norm(at - top) == pytest.approx(0.004, abs=1e-9)
    assert np.linalg.norm(at - spot) == pytest.approx(np.linalg.norm(top - spot) - 0.004, abs=1e-9)
    assert slot.support_height == pytest.approx(0.025)


def test_auto_calibration_is_done_once_per_profile_and_seed_and_reused(tmp_path, monkeypatch):
    """``--arm-calibration auto`` keeps each seed's calibration: a second level with the same seed and
    profile reuses it (the same arm), another seed or profile calibrates afresh, a damaged file is redone,
    and a fresh result plans exactly like its cached copy."""
    import types

    import armbt.drivers.sim as sim
    from armbt.calibration import auto as ac

    monkeypatch.setenv("ARMBT_CACHE", str(tmp_path))
    runs = []

    class FakeBackend:
        world = types.SimpleNamespace(attach_marker=lambda: None)
        camera = types.SimpleNamespace(config=types.SimpleNamespace(depth=False))

        def close(self):
            pass

    def fake_open_sim(scene, seed, realism=None, model=None):
        runs.append((seed, realism))
        return FakeBackend()

    def fake_calibrate(backend):
        seed = runs[-1][0]
        return ac.ArmCalibration(offsets=np.radians([0.123456789 * seed, -0.2, 0.3, 0.05, 0.0]),
                                 compliance=0.0123456789), {}

    monkeypatch.setattr(sim, "open_sim", fake_open_sim)
    monkeypatch.setattr(ac, "calibrate_arm", fake_calibrate)

    first = ac.calibrate_sim_arm(3, "typical", 5)
    again = ac.calibrate_sim_arm(3, "typical", 5)
    assert len(runs) == 1
    np.testing.assert_array_equal(first.offsets, again.offsets)
    assert first.compliance == again.compliance
    ac.calibrate_sim_arm(4, "typical", 5)
    ac.calibrate_sim_arm(3, "harsh", 5)
    assert [seed for seed, _ in runs] == [3, 4, 3]
    for entry in (tmp_path / "arm-calibration").iterdir():
        entry.write_text("not: a calibration\n")
    ac.calibrate_sim_arm(3, "typical", 5)
    assert len(runs) == 4
    monkeypatch.setenv("ARMBT_CACHE", "off")
    ac.calibrate_sim_arm(3, "typical", 5)
    assert len(runs) == 5
