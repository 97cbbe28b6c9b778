"""Friction grasps with IK-only targets: pick, lift, place, stack; velocity limits; determinism."""

import numpy as np
import pytest

from armbt.drivers.sim.scenes import scene_from_dict

from scripted import Runner

pytestmark = pytest.mark.sim

SCENE = {"blocks": [{"colour": "red", "size": "large", "x": 0.15, "y": 0.20, "yaw": 0.3},
                    {"colour": "blue", "size": "small", "x": -0.15, "y": 0.22, "yaw": -0.2},
                    {"colour": "green", "size": "large", "x": -0.05, "y": 0.32, "yaw": 0.1}]}


def _pick_place_stack(sim, weld=False):
    backend = sim(scene_from_dict(SCENE), camera=False, weld_grasp=weld)
    world, r = backend.world, Runner(backend)
    report = {}
    for i, target in ((0, (0.0, 0.25)), (1, None)):
        block = world.blocks()[i]
        held = r.pick(block.position, block.edge, block.yaw)
        lifted = world.blocks()[i].position[2] - block.position[2]
        if target is None:  # stack on block 0
            base = world.blocks()[0]
            target, surface = tuple(base.position[:2]), base.position[2]
        else:
            surface = 0.0
        r.place(target, surface, block.edge)
        after = world.blocks()[i]
        report[i] = dict(held=held, lifted=lifted, error=float(np.linalg.norm(after.position[:2] - target)),
                         level=after.level, opening=backend.arm.gripper_opening())
    return backend, r, report


def test_pick_lift_place_and_stack_by_friction(sim):
    backend, r, report = _pick_place_stack(sim)
    assert not backend.world.weld_grasp
    for i in (0, 1):
        assert report[i]["held"], report
        assert report[i]["lifted"] >= 0.095, report  # lifted 100 mm with the gripper
        assert report[i]["error"] <= 0.005, report
    assert report[0]["level"] == 0 and report[1]["level"] == 1  # the small block sits on the large one
    # the commanded trajectories stay within the velocity limits; the measured joints (PD tracking) too,
    # within 2 % of overshoot
    vmax = backend.arm.model.velocity_limits
    assert np.all(r.peak_cmd <= vmax * (1 + 1e-9)), r.peak_cmd
    assert np.all(r.peak_meas <= vmax * 1.02), r.peak_meas
    # the arm touched only the blocks it moved (and block 0 again, as the base of the stack)
    assert backend.world.contacts_except(0, 1) == 0
    assert 2 not in backend.world.contacts()


def test_same_scripted_motion_gives_identical_final_poses(sim):
    finals = []
    for _ in range(2):
        backend, _r, _rep = _pick_place_stack(sim)
        finals.append(np.array([np.r_[b.centre, b.orientation] for b in backend.world.blocks()]))
        backend.close()
    assert np.array_equal(finals[0], finals[1])


def test_closing_on_nothing_is_not_holding(sim):
    backend = sim(None, camera=False)
    r = Runner(backend)
    r.gripper(True)
    assert not backend.arm.is_holding()
    assert backend.arm.gripper_opening() == pytest.approx(backend.arm.model.gripper_min, abs=1e-3)
    r.gripper(False)
    assert backend.arm.gripper_opening() == pytest.approx(backend.arm.model.gripper_max, abs=1e-3)


def test_trajectory_outside_limits_is_refused(sim):
    from armbt.drivers.base import JointTrajectory
    from armbt.errors import ArmbtError

    backend = sim(None, camera=False)
    q = backend.arm.joint_positions()
    bad = q.copy()
    bad[2] = 3.0
    with pytest.raises(ArmbtError, match="elbow"):
        backend.arm.execute(JointTrajectory([0.0, 1.0], [q, bad]))
    assert not backend.arm.is_moving()


def test_weld_grasp_is_a_debug_switch_that_glues_and_releases(sim):
    backend, r, report = _pick_place_stack(sim, weld=True)
    assert backend.world.weld_grasp
    assert report[0]["held"] and report[0]["error"] <= 0.005
    assert backend.arm._weld is None  # released on open


# small blocks unstacked with a little perception error: with plain pad friction these three crept
# 4-8 mm across the pads (or tilted and wedged the fingers open) on a fast carry
CREEP_CASES = [(0.2657, 0.1477, 0.5675, (0.0, -0.0025, -0.0094)),
               (0.2529, 0.0832, 0.3454, (-0.0022, 0.0004, -0.0140)),
               (-0.0725, 0.2061, 0.3539, (0.0007, -0.0013, 0.0259))]


@pytest.mark.parametrize("x, y, yaw, err", CREEP_CASES)
def test_a_small_block_stays_put_in_the_grip_through_a_fast_carry(sim, x, y, yaw, err):
    import math

    from armbt.kinematics import solve
    from armbt.planning.trajectory import move

    scene = {"blocks": [{"colour": "red", "size": "large", "x": x, "y": y, "yaw": yaw},
                        {"colour": "blue", "size": "small", "x": x, "y": y, "yaw": yaw + 0.05, "on": 0}]}
    backend = sim(scene_from_dict(scene), camera=False)
    world, r = backend.world, Runner(backend)
    small = world.blocks()[1]
    assert r.pick((small.position[0] + err[0], small.position[1] + err[1], small.position[2]), small.edge,
                  small.yaw + err[2])
    for z in (0.25, 0.12):  # full speed across the board and down
        q = solve(backend.arm.model, (-0.12, 0.15, z), [-math.pi / 2], block_yaw=0.0)
        r.run(move(backend.arm.model, backend.arm.joint_positions(), q, speed=1.0))
    grip = world.gripper_pose()
    in_hand = (np.linalg.inv(grip) @ np.r_[world.blocks()[1].centre, 1])[:3]
    assert np.linalg.norm(in_hand) <= 0.003, in_hand
    assert backend.arm.gripper_opening() <= 0.035  # squeezing a square block, not wedged across a corner
    r.place((-0.12, 0.15), 0.0, small.edge)
    placed = world.blocks()[1]
    assert placed.level == 0
    assert np.hypot(placed.position[0] + 0.12, placed.position[1] - 0.15) <= 0.004
