"""goal_met counts the blocks it sees against the run's first detection: a block gone from every list (off the
board, out of the camera's view) must not leave "every block seen is in place" true (a run would end SUCCESS
with a block on the floor)."""

import textwrap

from toys import fake_backend

from armbt.bt import run_tree
from armbt.planning.layout import count_blocks

SMALL = "{{colour: {c}, size: small, position: [{x}, -0.1, 0.025], yaw: 0, level: {lv}}}"
LARGE = "{{colour: {c}, size: large, position: [{x}, -0.1, 0.038], yaw: 0, level: 0}}"


def goal_run(tmp_path, at_start: list[str], now: list[str], distractors=(), distractors_at_start=None,
             layout="{by_size: {}}", check=None) -> dict:
    path = tmp_path / "t.yaml"
    first = ("" if distractors_at_start is None else
             f"\n            - toy_emit: {{into: distractors_at_start, value: [{', '.join(distractors_at_start)}]}}")
    path.write_text(textwrap.dedent(f"""
        root:
          sequence:
            - toy_emit: {{into: blocks_at_start, value: [{", ".join(at_start)}]}}{first}
            - toy_emit: {{into: blocks, value: [{", ".join(now)}]}}
            - toy_emit: {{into: distractors, value: [{", ".join(distractors)}]}}
            - toy_emit: {{into: unexplained, value: []}}
            - goal_met: {check or f"{{layout: {layout}}}"}
        """))
    return run_tree(str(path), fake_backend(), handle_sigint=False)


def test_a_block_missing_since_the_start_is_not_in_place(tmp_path):
    sorted_now = [SMALL.format(c="red", x=-0.2, lv=0), LARGE.format(c="blue", x=0.2)]
    at_start = [*sorted_now, SMALL.format(c="yellow", x=0.3, lv=0).replace("-0.1", "0.1")]
    s = goal_run(tmp_path, at_start, sorted_now)
    assert s["status"] == "FAILURE", s["reason"]
    assert "2 blocks seen, 3 at the start" in s["failures"][-1]["reason"]
    # the same final board with nothing lost since the start: met
    assert goal_run(tmp_path, sorted_now, sorted_now)["status"] == "SUCCESS"


def test_a_stack_taken_apart_is_the_same_blocks(tmp_path):
    # at the start a small block hidden under a large one (the camera sees the top, level 1); at the end both
    # are sorted on the board: two blocks then, two now
    top = "{colour: blue, size: large, position: [0.3, 0.1, 0.063], yaw: 0, level: 1}"
    now = [SMALL.format(c="red", x=-0.2, lv=0), LARGE.format(c="blue", x=0.2)]
    assert goal_run(tmp_path, [top], now)["status"] == "SUCCESS"


def test_count_blocks_counts_hidden_blocks_once():
    def block(x, z, level, size="large", **kw):
        return {"colour": "red", "size": size, "position": [x, 0.1, z], "yaw": 0.0, "level": level, **kw}

    assert count_blocks([]) == 0
    assert count_blocks([block(0.1, 0.038, 0), block(0.2, 0.038, 0)]) == 2
    assert count_blocks([block(0.1, 0.076, 1)]) == 2  # a stack's top: the one under it is hidden
    assert count_blocks([block(0.1, 0.038, 0), block(0.105, 0.076, 1)]) == 2  # the lower one seen too
    assert count_blocks([block(0.1, 0.038, 0), block(0.2, 0.02, 0, kind="cylinder")]) == 1  # distractor


def test_a_stack_counts_as_few_blocks_as_fill_its_height():
    """Under a small top at 100 mm there are 75 mm: two large cubes (76) or three small ones (75), one
    millimetre apart -- the detector's level takes the nearer under depth noise (3), against which a board
    with every block in place would fail its goal check. The count is the fewer (2 + the top)."""
    def top(z, level, size="small"):
        return {"colour": "orange", "size": size, "position": [0.1, 0.1, z], "yaw": 0.0, "level": level}

    assert count_blocks([top(0.1001, 3)]) == 3
    assert count_blocks([top(0.0885, 2)]) == 3  # 63.5 mm under it: a large and a small, nothing else fits
    assert count_blocks([top(0.050, 1)]) == 2
    assert count_blocks([top(0.131, 4)]) == 5  # 106 mm fits nothing within 2 mm: the detector's level stands


def test_a_stack_read_one_block_too_high_at_the_start_is_not_a_loss(tmp_path):
    at_start = ["{colour: orange, size: small, position: [0.3, 0.1, 0.1001], yaw: 0, level: 3}"]
    now = [SMALL.format(c="orange", x=-0.2, lv=0), LARGE.format(c="blue", x=0.2), LARGE.format(c="red", x=0.1)]
    assert goal_run(tmp_path, at_start, now)["status"] == "SUCCESS"


def test_a_stack_built_by_the_run_is_counted_as_many_as_fill_its_height(tmp_path):
    """The other way round: six small cubes stacked, the top at 150 mm; 125 mm under it is five small (125) or
    two large and two small (126). Counted as few as possible at the end, against six spread on the board at
    the start, the built stack would fail the goal check; so the end may hold as many as fill the height (6),
    the start as few (6 on the board: 6)."""
    top = {"colour": "violet", "size": "small", "position": [0.1, 0.1, 0.150], "yaw": 0.0, "level": 5}
    assert count_blocks([top], most=True) == 6
    assert count_blocks([top]) == 5
    spread = [SMALL.format(c=c, x=x, lv=0) for c, x in
              zip(("red", "orange", "yellow", "green", "blue", "violet"), (-0.3, -0.2, -0.1, 0.1, 0.2, 0.3))]
    stack = "{colour: violet, size: small, position: [0.2, 0.15, 0.150], yaw: 0, level: 5}"
    s = goal_run(tmp_path, spread, [stack])
    assert "blocks seen" not in (s.get("reason") or ""), s["reason"]
    # a block really gone still shows: five small stacked (125 mm top: 4 under it, or 1 large + 2 small + ...)
    four_high = "{colour: blue, size: small, position: [0.2, 0.15, 0.125], yaw: 0, level: 4}"
    assert count_blocks([{"colour": "blue", "size": "small", "position": [0.2, 0.15, 0.125], "level": 4}],
                        most=True) == 5
    s = goal_run(tmp_path, spread, [four_high])
    assert s["status"] == "FAILURE" and "5 blocks seen, 6 at the start" in s["failures"][-1]["reason"]


def test_a_stack_top_read_two_millimetres_low_still_counts_as_few_as_it_may_hold():
    """Harsh realism can read a large top over two large cubes (114 mm) at 111.5 mm: 73.5 mm under it, 1.5 from
    three small cubes, 2.5 from two large ones. With a 2 mm bound only the three small would fit, the start
    would count 13 blocks where there are 12, and a board with every block in place would fail its goal check.
    The fewest takes both; the most stays three."""
    from armbt.planning.layout import blocks_under

    assert blocks_under(0.1115, "large") == 2 and blocks_under(0.1115, "large", most=True) == 3
    assert blocks_under(0.114, "large") == 2 and blocks_under(0.1135, "small") == 3  # 1 large + 2 small: 3
    top = {"colour": "green", "size": "large", "position": [0.28, 0.07, 0.1115], "level": 3}
    assert count_blocks([top]) == 3 and count_blocks([top], most=True) == 4


def test_a_cube_sized_distractor_the_start_did_not_have_leaves_the_goal_unchecked(tmp_path):
    """Under harsh realism a small cube can read as round at the end (a cube-sized distractor), and the count
    of a six-block stack -- as many cubes as may fill its height -- then hides its loss. A cube-sized
    distractor where the first detect had none leaves the goal unchecked; one there from the start (a real
    distractor), or one no cube could be, does not."""
    board = [SMALL.format(c="red", x=-0.2, lv=0), LARGE.format(c="blue", x=0.2)]
    misread = "{colour: violet, position: [-0.30, 0.026, 0.025], reason: round, cube_sized: true}"
    strip = "{colour: violet, position: [-0.30, 0.026, 0.025], reason: size 19x4 mm, cube_sized: false}"

    def run(now, at_start):
        return goal_run(tmp_path, board, board, now, at_start)

    s = run([misread], [])
    assert s["status"] == "FAILURE" and "cube-sized distractor" in s["failures"][-1]["reason"], s["reason"]
    assert "violet at (-300, 26) mm" in s["failures"][-1]["reason"]
    assert run([misread], [misread.replace("-0.30", "-0.31")])["status"] == "SUCCESS"  # there from the start
    assert run([strip], [])["status"] == "SUCCESS"
    assert run([], [])["status"] == "SUCCESS"


def test_one_size_stacks_leave_no_slack_to_hide_a_lost_block(tmp_path):
    """The large orange block off the board, the large stack's top at 190 mm and the small one's at 147 mm:
    counted as many as may fill their heights they make 13 blocks, at least as many as the 12 at the start, and
    the loss would go unseen. The goal's stacks are of one size (rainbow_stacks),
    so a top counts cubes of its size only: 4 large and 5 small under them, 11 blocks."""
    rainbow = ("red", "orange", "yellow", "green", "blue", "violet")
    start = [LARGE.format(c=c, x=0.05 * k) for k, c in enumerate(rainbow)]
    start += [SMALL.format(c=c, x=-0.05 * k - 0.02, lv=0) for k, c in enumerate(rainbow)]
    now = ["{colour: violet, size: large, position: [0.141, -0.110, 0.1909], yaw: 0, level: 4}",
           "{colour: violet, size: small, position: [-0.141, -0.110, 0.1472], yaw: 0, level: 5}"]
    s = goal_run(tmp_path, start, now, layout="{rainbow_stacks: {}}")
    assert s["status"] == "FAILURE" and "11 blocks seen, 12 at the start" in s["failures"][-1]["reason"], s["reason"]
    tops = [{"colour": "violet", "size": "large", "position": [0.141, -0.11, 0.1909], "level": 4},
            {"colour": "violet", "size": "small", "position": [-0.141, -0.11, 0.1472], "level": 5}]
    assert count_blocks(tops, most=True) == 13  # counted as any stack may be built: the loss hidden
    assert count_blocks(tops, most=True, one_size=True) == 11


def test_a_goal_of_parts_checks_each_block_by_the_parts_naming_it(tmp_path):
    # large blocks sorted by size, small ones in a stack at (0.1, 0.2): a small block on the left side is sorted
    # by size but not in the stack -- the part naming it is unmet
    goal = ("{goal: {all: [{layout: by_size, where: {size: large}}, "
            "{layout: {stack: {at: [[0.1, 0.2]]}}, where: {size: small}}]}}")
    stacked = SMALL.format(c="red", x=0.1, lv=0).replace("-0.1,", "0.2,")
    large = LARGE.format(c="blue", x=0.2)
    assert goal_run(tmp_path, [stacked, large], [stacked, large], check=goal)["status"] == "SUCCESS"
    beside = SMALL.format(c="red", x=-0.2, lv=0)
    s = goal_run(tmp_path, [beside, large], [beside, large], check=goal)
    assert s["status"] == "FAILURE" and "1 of 2 blocks not in place (small red" in s["failures"][-1]["reason"]
    # the same board under a goal that names only the large blocks: the small one is no part's business
    only_large = "{goal: {layout: by_size, where: {size: large}}}"
    assert goal_run(tmp_path, [beside, large], [beside, large], check=only_large)["status"] == "SUCCESS"
    only_green = "{goal: {layout: by_size, where: {colour: green}}}"
    s = goal_run(tmp_path, [beside, large], [beside, large], check=only_green)
    assert "no block seen is one the goal names" in s["failures"][-1]["reason"]


def test_a_block_still_in_the_fingers_is_never_in_place(tmp_path):
    # a fix that lifted a block and then found no slot for it: the look parks the arm with the block out of
    # the camera's view, and every block seen is in place -- but the goal is not met while the fingers hold one
    from armbt.bt import run_tree

    board = [SMALL.format(c="red", x=-0.2, lv=0), LARGE.format(c="blue", x=0.2)]
    path = tmp_path / "t.yaml"
    path.write_text(textwrap.dedent(f"""
        root:
          sequence:
            - toy_emit: {{into: blocks_at_start, value: [{", ".join(board)}]}}
            - toy_emit: {{into: blocks, value: [{", ".join(board)}]}}
            - toy_emit: {{into: unexplained, value: []}}
            - toy_emit: {{into: holding, value: {{block: {{colour: violet, size: large}}, held: null}}}}
            - goal_met: {{layout: {{by_size: {{}}}}}}
        """))
    backend = fake_backend()
    backend.arm.is_holding = lambda: True
    s = run_tree(str(path), backend, handle_sigint=False)
    assert s["status"] == "FAILURE"
    assert "the gripper still holds the violet large block" in s["failures"][-1]["reason"]
    backend = fake_backend()
    backend.arm.is_holding = lambda: False  # the fingers lost it on the way: the count decides, as without one
    assert run_tree(str(path), backend, handle_sigint=False)["status"] == "SUCCESS"
