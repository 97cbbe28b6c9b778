"""Friction grasps with IK-only targets: pick, lift, place, stack; velocity limits; determinism."""

import numpy as np
import pytest
from scripted import Runner

from armbt.drivers.sim.scenes import scene_from_dict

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


@pytest.mark.parametrize("friction", [0.8, 1.2])  # the typical profile's +-20 % on the pads' 1.0
def test_a_pinched_block_does_not_creep_in_fast_swings(sim, friction):
    """Four full-speed 2.4 rad waist swings (pi rad/s, 4 pi rad/s^2) with a large block in the fingers: it
    stays within 3 mm of where it was pinched. The pads hold it with 20 N of friction against 0.09 N of
    centrifugal pull; without friction anchors PyBullet let it creep 11.8 mm along the pads."""
    from armbt.planning.trajectory import move

    backend = sim(scene_from_dict(SCENE), camera=False)
    world, r = backend.world, Runner(backend)
    for body, *_ in world.blocks_meta:
        world.p.changeDynamics(body, -1, lateralFriction=friction, physicsClientId=world.client)
    block = world.blocks()[0]
    assert r.pick(block.position, block.edge, block.yaw)

    def in_fingers():
        T = backend.world.gripper_pose()
        return T[:3, :3].T @ (world.blocks()[0].centre - T[:3, 3])

    start, worst = in_fingers(), 0.0
    for k in range(4):
        q = backend.arm.joint_positions().copy()
        q[0] = 1.2 if k % 2 == 0 else -1.2
        backend.arm.execute(move(r.model, backend.arm.joint_positions(), q))
        while backend.arm.is_moving():
            backend.clock.advance(0.02)
            worst = max(worst, float(np.linalg.norm(in_fingers() - start)))
    assert backend.arm.is_holding()
    assert worst < 0.003, f"the block crept {1000 * worst:.1f} mm in the fingers"

