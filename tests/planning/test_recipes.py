"""Seed and adaptive pickup/place plans: limits, FK at the intended points, clearance, fewer hops."""

import math

import numpy as np
import pytest

from armbt.errors import Unreachable
from armbt.kinematics import fk
from armbt.model import ArmModel
from armbt.planning.recipes import (
    ADAPTIVE,
    SEED,
    Held,
    arm_points,
    check_plan,
    grasp_point,
    plan_pickup,
    plan_place,
    release_point,
    yaw_error,
)

M = ArmModel.rx200()


def blk(colour, size, x, y, level=0, yaw=0.0):
    edge = {"large": 0.038, "small": 0.025}[size]
    return {"colour": colour, "size": size, "position": [x, y, edge * (level + 1)], "yaw": yaw, "level": level}


BLOCKS = [blk("red", "large", 0.10, 0.25, yaw=0.3), blk("blue", "small", -0.20, 0.18, yaw=-0.5),
          blk("green", "large", 0.28, 0.12), blk("yellow", "small", 0.0, 0.33, yaw=0.7)]


def assert_plan_sane(plan):
    for s in plan:
        assert s.q.shape == (5,)
        assert M.within_limits(s.q), (s.name, s.q)
        if s.xyz is not None:
            np.testing.assert_allclose(fk(M, s.q)[:3, 3], s.xyz, atol=1e-9, err_msg=s.name)


def test_arm_points_end_at_fk():
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.uniform(M.joint_limits[:, 0], M.joint_limits[:, 1])
        a = arm_points(M, q)
        np.testing.assert_allclose(a["gripper"], fk(M, q)[:3, 3], atol=1e-12)
        # link lengths are preserved
        assert np.linalg.norm(a["wrist"] - a["elbow"]) == pytest.approx(M.ik_lengths[3], abs=1e-9)
        assert np.linalg.norm(a["elbow"] - a["shoulder"]) == pytest.approx(M.upper_arm_length, abs=1e-9)


@pytest.mark.parametrize("strategy", ["seed", "adaptive"])
@pytest.mark.parametrize("b", BLOCKS)
def test_pickup_reaches_the_grasp_point_vertically(strategy, b):
    plan = plan_pickup(M, b, strategy, obstacles=BLOCKS)
    assert_plan_sane(plan)
    grasp = next(s for s in plan if s.name == "grasp")
    assert grasp.gripper == "close"
    T = fk(M, grasp.q)
    top = b["position"][2]
    edge = {"large": 0.038, "small": 0.025}[b["size"]]
    np.testing.assert_allclose(T[:3, 3], [b["position"][0], b["position"][1], top - 0.5 * edge], atol=1e-9)
    assert T[2, 1] == pytest.approx(-1.0, abs=1e-9)  # gripper axis straight down
    # fingers square to the block: finger axis yaw == block yaw mod 90 deg
    assert yaw_error(math.atan2(T[1, 0], T[0, 0]), b["yaw"]) < 1e-9
    # the gripper opens before it descends, the descent and lift are straight
    names = plan.names
    assert any(s.gripper == "open" for s in plan.steps[:names.index("descend")])
    assert plan[names.index("descend")].cartesian and plan[names.index("lift")].cartesian
    assert check_plan(M, plan, BLOCKS) == []


def test_seed_pickup_follows_the_recipe():
    plan = plan_pickup(M, BLOCKS[0], "seed", obstacles=BLOCKS)
    assert plan.names == ["rotate", "hover", "approach", "descend", "grasp", "lift", "retreat", "over_base"]
    # rotate turns the waist only, toward the block
    np.testing.assert_allclose(plan[0].q[1:], plan.start_q[1:])
    assert plan[0].q[0] == pytest.approx(math.atan2(-0.10, 0.25))
    hover = fk(M, plan[1].q)[:3, 3]
    np.testing.assert_allclose(hover, [0.10, 0.25, SEED.hover_height], atol=1e-9)
    app = fk(M, plan[2].q)[:3, 3]
    np.testing.assert_allclose(app, grasp_point(BLOCKS[0]) + [0, 0, SEED.approach_offset], atol=1e-9)
    # retreat is the hover point again, over_base is close to the base axis
    np.testing.assert_allclose(fk(M, plan[6].q)[:3, 3], hover, atol=1e-9)
    ob = fk(M, plan[7].q)[:3, 3]
    assert math.hypot(ob[0], ob[1]) == pytest.approx(SEED.over_base_radius)


def test_adaptive_is_shorter_on_a_clear_board():
    start = np.zeros(5)
    for b in BLOCKS:
        seed = plan_pickup(M, b, "seed", obstacles=BLOCKS, start_q=start)
        adap = plan_pickup(M, b, "adaptive", obstacles=BLOCKS, start_q=start)
        assert len(adap) < len(seed)
        assert adap.joint_path_length() < seed.joint_path_length()
        assert adap.duration(M) < seed.duration(M)
        assert "hover" not in adap.names and "over_base" not in adap.names
        # a full pick-and-place cycle
        sp = plan_place(M, (0.2, -0.1), 0.0, 0.0, "seed", held=seed.held, start_q=seed.end_q)
        ap = plan_place(M, (0.2, -0.1), 0.0, 0.0, "adaptive", held=adap.held, start_q=adap.end_q)
        assert len(ap) + len(adap) < len(sp) + len(seed)
        assert ap.joint_path_length() + adap.joint_path_length() < sp.joint_path_length() + seed.joint_path_length()
        assert_plan_sane(sp)
        assert_plan_sane(ap)


@pytest.mark.parametrize("strategy", ["seed", "adaptive"])
def test_place_is_square_and_at_the_support(strategy):
    pick = plan_pickup(M, BLOCKS[0], strategy)  # block yaw 0.3
    for yaw in (0.0, 0.4):
        plan = plan_place(M, (0.2, -0.1, 0.0), yaw, 0.038, strategy, held=pick.held, start_q=pick.end_q)
        assert_plan_sane(plan)
        rel = next(s for s in plan if s.name == "release")
        assert rel.gripper == "open"
        T = fk(M, rel.q)
        # gripper point: block bottom 4 mm above the 38 mm support, block grasped at mid height
        np.testing.assert_allclose(T[:3, 3], [0.2, -0.1, 0.038 + SEED.release_gap + 0.019], atol=1e-9)
        assert T[2, 1] == pytest.approx(-1.0, abs=1e-9)
        assert yaw_error(plan.placed_yaw, yaw) < 1e-9
        # the block's yaw relative to the fingers carries over: world yaw of fingers + offset == wanted
        finger = math.atan2(T[1, 0], T[0, 0])
        assert yaw_error(finger + pick.held.yaw_offset, yaw) < 1e-9
    assert np.allclose(release_point((0.2, -0.1), 0.0, Held.of("small")), [0.2, -0.1, 0.004 + 0.0125])


def test_far_block_falls_back_to_a_tilted_grasp_with_the_seed_staging_point():
    b = blk("red", "large", 0.0, 0.43)  # beyond vertical reach
    plan = plan_pickup(M, b, "seed")
    assert_plan_sane(plan)
    assert -math.pi / 2 < plan.psi < 0
    app = fk(M, plan[plan.names.index("approach")].q)[:3, 3]
    g = grasp_point(b)
    t1, psi = math.atan2(-g[0], g[1]), plan.psi
    # seed: stage = block + 0.1 (cos(-psi) sin(t1), -cos(-psi) cos(t1), sin(-psi))
    stage = g + plan.approach_offset * np.array([math.cos(-psi) * math.sin(t1), -math.cos(-psi) * math.cos(t1),
                                                 math.sin(-psi)])
    np.testing.assert_allclose(app, stage, atol=1e-9)


def test_unreachable_block_raises_with_a_reason():
    with pytest.raises(Unreachable) as err:
        plan_pickup(M, blk("red", "large", 0.0, 0.70), "adaptive")
    msg = str(err.value)
    assert "pick up the large red block" in msg and "out of reach" in msg and "psi -90" in msg
    with pytest.raises(Unreachable, match="place"):
        plan_place(M, (0.45, 0.45), 0.0, 0.0, "seed", held="large")


def test_adaptive_hops_over_a_tall_stack_in_the_way():
    # a 4-high stack right between the home pose's gripper and a low target behind it
    start = np.zeros(5)
    target = blk("red", "small", 0.0, 0.16)
    tower = [blk(c, "large", 0.0, 0.26, level=k) for k, c in enumerate(["orange", "yellow", "green", "blue"])]
    seed = plan_pickup(M, target, "seed", obstacles=tower, start_q=start)
    adap = plan_pickup(M, target, "adaptive", obstacles=tower, start_q=start)
    assert check_plan(M, adap, tower) == []
    assert check_plan(M, seed, tower) == []
    # the direct route would sweep through the tower, so adaptive added a hop
    assert any(n in adap.names for n in ("hover", "rise")), adap.notes
    clear = plan_pickup(M, target, "adaptive", obstacles=[], start_q=start)
    assert "hover" not in clear.names


def test_a_neighbour_turns_the_fingers_or_blocks():
    # neighbour 45 mm away along x: the fingers must open along y, not x
    target = blk("red", "large", 0.0, 0.25)
    nb = [blk("green", "large", 0.045, 0.25), blk("blue", "large", -0.045, 0.25)]
    plan = plan_pickup(M, target, "adaptive", obstacles=nb)
    T = fk(M, plan[plan.names.index("grasp")].q)
    finger = np.array([T[0, 0], T[1, 0]])
    assert abs(finger[0]) < 1e-6  # finger axis along y
    # boxed in on all four sides at 45 mm: no finger orientation fits
    box = nb + [blk("blue", "large", 0.0, 0.295), blk("violet", "large", 0.0, 0.205)]
    with pytest.raises(Unreachable, match="hit"):
        plan_pickup(M, target, "adaptive", obstacles=box)


def test_plans_are_deterministic():
    a = plan_pickup(M, BLOCKS[1], "adaptive", obstacles=BLOCKS)
    b = plan_pickup(M, BLOCKS[1], "adaptive", obstacles=BLOCKS)
    assert a.names == b.names and all(np.array_equal(x.q, y.q) for x, y in zip(a, b))


def test_params_override():
    plan = plan_pickup(M, BLOCKS[0], "seed", params={"hover_height": 0.25})
    np.testing.assert_allclose(fk(M, plan[1].q)[2, 3], 0.25, atol=1e-9)
    with pytest.raises(ValueError):
        plan_pickup(M, BLOCKS[0], "fast")
    assert ADAPTIVE.approach_offset < SEED.approach_offset


@pytest.mark.parametrize("strategy", ["seed", "adaptive"])
def test_a_far_block_is_still_grasped_vertically_when_only_a_short_approach_reaches(strategy):
    # 394 mm out: straight above is reachable only 30 mm up. The block leaves with the gripper, so the
    # retreat must not be checked against its old spot -- otherwise the plan falls back to psi -60, a
    # grasp across the block's diagonal (it is 27 deg off the radial heading) that slips in transit
    far = blk("violet", "small", 0.354, 0.174, yaw=-0.017)
    plan = plan_pickup(M, far, strategy, obstacles=[far])
    assert plan.psi == pytest.approx(-math.pi / 2)
    assert plan.approach_offset == pytest.approx(0.03)
    assert check_plan(M, plan, [far]) == []
    # the block still counts on the way in: a plan whose approach sweeps through it is refused
    on_top = blk("violet", "small", 0.354, 0.174, level=1)
    assert check_plan(M, plan, [on_top]) != []


def test_a_block_grasped_at_a_pitch_is_set_down_at_that_pitch():
    # 400 mm out the vertical grasp does not reach: psi -60. In a vertical gripper that block would hang
    # 30 deg tilted and land off its slot (a stack built on it falls)
    far = blk("red", "large", 0.0, 0.40)
    pick = plan_pickup(M, far, "seed")
    assert pick.psi == pytest.approx(-math.pi / 3) and pick.held.psi == pytest.approx(pick.psi)
    for strategy in ("seed", "adaptive"):
        put = plan_place(M, (0.15, -0.10), strategy=strategy, held=pick.held, start_q=pick.end_q)
        assert put.psi == pytest.approx(pick.psi)
    near = plan_pickup(M, blk("red", "large", 0.10, 0.25), "seed")
    assert near.held.psi == pytest.approx(-math.pi / 2)
    assert plan_place(M, (0.15, -0.10), held=near.held, start_q=near.end_q).psi == pytest.approx(-math.pi / 2)


def test_first_placeable_sets_refused_slots_aside_and_says_why_it_gave_up():
    from armbt.errors import ArmbtError
    from armbt.planning.layout import Slot
    from armbt.planning.recipes import first_placeable

    offered = []

    def choose(reserved):
        x = 0.1 + 0.05 * len(reserved)  # the next spot along, past every one set aside
        offered.append(x)
        return Slot(position=(x, -0.1, 0.038), support_height=0.0)

    def plan(slot):
        if slot.position[0] < 0.19:
            raise ArmbtError(f"finger would hit something at x = {slot.position[0]:.2f}")
        return "plan"

    slot, got = first_placeable(choose, plan, tries=5)
    assert got == "plan" and slot.position[0] == pytest.approx(0.2) and len(offered) == 3
    with pytest.raises(ArmbtError, match="among 2 tried: finger would hit something at x = 0.15"):
        first_placeable(choose, plan, tries=2)


def test_a_held_block_swung_into_the_arms_own_base_is_a_collision():
    """The base box (the model's ``links[0].size``) is an obstacle for what the hand carries: a small block
    swung from (-115, 126) to (-132, -105) mm at lift height passes the base's corner, catches, and is forced
    out of the fingers."""
    from armbt.planning.body import _solve_any
    from armbt.planning.clearance import path_collisions
    from armbt.planning.params import ADAPTIVE
    from armbt.planning.plans import Held

    held = Held("small", 0.025, 0.0125, 0.0, "red", psi=-math.pi / 2)
    half_x, half_y, top = (0.5 * M.links[0].size[0], 0.5 * M.links[0].size[1], M.links[0].size[2])

    def q_at(x, y, z):
        return _solve_any(M, (x, y, z), [-math.pi / 2]).q

    # the block's corner 5 mm inside the base's footprint, its bottom below the base's top
    corner_in = q_at(-(half_x + 0.0125 - 0.005), -(half_y + 0.02), top - 0.01 + 0.0125)
    assert any("held block would hit the arm's base" in r for r in path_collisions(M, [corner_in], [], held, ADAPTIVE))
    # the same spot 25 mm above the base's top, and level with it but 30 mm out: clear
    above = q_at(-(half_x + 0.0125 - 0.005), -(half_y + 0.02), top + 0.025 + 0.0125)
    beside = q_at(-(half_x + 0.0125 + 0.03), -(half_y + 0.02), top - 0.01 + 0.0125)
    assert path_collisions(M, [above], [], held, ADAPTIVE) == []
    assert path_collisions(M, [beside], [], held, ADAPTIVE) == []
    # the empty hand there is not refused (the twin's gripper clears the places beside the base)
    assert path_collisions(M, [corner_in], [], None, ADAPTIVE) == []


def test_the_base_box_the_planner_avoids_is_the_one_the_twin_builds():
    """One definition (kinematics.base_box): the model file's base size, else the RX200 footprint up to the
    waist joint -- an arm file whose base lists no size still gets a base in the clearance check."""
    from armbt.kinematics import base_box, joint_frames
    from armbt.planning.body import _solve_any
    from armbt.planning.clearance import path_collisions
    from armbt.planning.params import ADAPTIVE
    from armbt.planning.plans import Held

    assert base_box(M) == pytest.approx(M.links[0].size)
    data = M.to_dict()
    data["links"][0].pop("size")
    bare = ArmModel.from_dict(data)
    waist_z = joint_frames(bare, np.zeros(bare.n))[0, 2, 3]
    assert base_box(bare) == pytest.approx((0.249, 0.103, waist_z))
    held = Held("small", 0.025, 0.0125, 0.0, "red", psi=-math.pi / 2)
    # the held block's corner over the base's corner, its bottom 7.5 mm above the board
    q = _solve_any(bare, (-0.130, -0.07, 0.0125 + 0.02), [-math.pi / 2]).q
    assert any("arm's base" in r for r in path_collisions(bare, [q], [], held, ADAPTIVE))


def test_a_plan_asked_for_again_from_the_same_joints_is_the_first_plan_not_planned_again(monkeypatch):
    # plan_slot's placeable check plans the place, and the place node asks again in the same tick: a real
    # arm stood still for the second planning (up to 0.7 s a block on event1-l3 over the bus)
    from armbt.planning import recipes

    calls = []
    real = recipes._plan_at
    monkeypatch.setattr(recipes, "_plan_at", lambda *a, **k: calls.append(1) or real(*a, **k))
    start = np.array([0.31, -0.23, 0.17, 0.41, 0.05])  # joints no other test plans from
    ask = dict(strategy="adaptive", held="large", obstacles=BLOCKS)
    a = plan_place(M, (0.15, 0.2), start_q=start, **ask)
    assert len(calls) == 1
    b = plan_place(M, (0.15, 0.2), start_q=start + 0.002, **ask)  # within two encoder ticks: the same plan
    assert len(calls) == 1 and b.names == a.names and all(np.array_equal(x.q, y.q) for x, y in zip(a, b))
    b.steps.append(b.steps[-1])  # the motion nodes add steps and blends to the plan they get ...
    b.steps[0].blend = 0.5
    c = plan_place(M, (0.15, 0.2), start_q=start, **ask)  # ... which the next ask does not see
    assert c.names == a.names and c.steps[0].blend == a.steps[0].blend and len(calls) == 1
    plan_place(M, (0.15, 0.2), start_q=start + 0.01, **ask)  # the arm has moved: planned again
    assert len(calls) == 2
    plan_place(M, (0.15, 0.2), start_q=start, strategy="adaptive", held="large", obstacles=BLOCKS[:2])
    assert len(calls) == 3  # the board changed: planned again


def test_a_blocked_end_of_plan_is_checked_once_not_once_per_route_to_it(monkeypatch):
    # what follows the approach point is the same whatever the route there: a place boxed in by its neighbours
    # fails without one route being tried (a retreat into a neighbour would fail every route in turn)
    from armbt.planning import routes

    tried = []
    real = routes._transit_routes

    def counting(*a, **k):
        for route in real(*a, **k):
            tried.append(route[2])
            yield route

    monkeypatch.setattr(routes, "_transit_routes", counting)
    box = [blk("green", "large", 0.045, 0.25), blk("blue", "large", -0.045, 0.25),
           blk("blue", "large", 0.0, 0.295), blk("violet", "large", 0.0, 0.205)]
    with pytest.raises(Unreachable, match="would hit"):
        plan_place(M, (0.0, 0.25), strategy="adaptive", held="large", obstacles=box)
    assert tried == []
    plan = plan_place(M, (0.0, 0.25), strategy="adaptive", held="large", obstacles=box[:2])
    assert tried and check_plan(M, plan, box[:2]) == []


def test_a_place_carries_its_block_along_the_route_and_the_check_sees_it():
    # the route to a place's approach point (hover, rise) is checked with the block in the hand: it sweeps
    # through what the hand passes over and can be knocked out of the fingers
    tower = [blk("green", "large", 0.0, 0.25, level=3)]  # in the way at the start: the place hops
    start = plan_pickup(M, blk("red", "large", -0.1, 0.2), "adaptive").steps[-1].q
    plan = plan_place(M, (0.1, 0.28), strategy="adaptive", held="large", obstacles=tower, start_q=start)
    release = plan.names.index("release")
    assert any(n in plan.names[:release] for n in ("hover", "rise")), plan.notes
    assert all(s.holding for s in plan.steps[:release + 1])
