"""The scorer on hand-made final layouts: each rule earns and withholds points for the right reason."""

import pytest

from armbt.errors import ArmbtError
from armbt.scoring import columns, score

E = {"large": 0.038, "small": 0.025}


def blk(colour, size, x, y, below=0.0, **kw):
    return {"colour": colour, "size": size, "position": [x, y, below + E[size]], "yaw": 0.0, **kw}


def tower(colours, size, x, y, sizes=None):
    out, z = [], 0.0
    for k, c in enumerate(colours):
        s = sizes[k] if sizes else size
        out.append(blk(c, s, x, y, below=z))
        z += E[s]
    return out


def test_event1_counts_each_rule():
    final = [blk("red", "large", 0.2, -0.1),  # ok
             blk("blue", "small", -0.2, -0.1),  # ok
             blk("green", "large", -0.2, -0.12),  # wrong side
             blk("yellow", "small", -0.2, 0.05),  # positive half
             blk("red", "small", -0.3, -0.1, below=0.038),  # not on the board (on something)
             blk("orange", "large", 0.3, -0.1)]
    r = score("event1", final)
    assert r.score == 90 and r.max_score == 180 and not r.success
    reasons = [e.reason for e in r.breakdown]
    assert "wrong side" in reasons[2] and "negative half-plane" in reasons[3] and "not resting" in reasons[4]
    assert score(1, final[:2] + final[5:]).success


def test_event1_max_comes_from_the_initial_layout():
    initial = [blk("red", "large", 0.1, 0.2), blk("blue", "small", 0.0, 0.2)]
    final = [blk("red", "large", 0.2, -0.1)]  # the other block fell off and vanished
    r = score("event1", final, initial)
    assert r.score == 30 and r.max_score == 60 and not r.success


def test_event2_stacks_on_tags():
    final = (tower(["red", "green", "blue"], "large", -0.25, -0.025)
             + tower(["red", "green", "blue"], "small", 0.25, -0.025))
    r = score("event2", final)
    assert r.success and r.score == 180
    # off the tag by 3 cm, and a stack only 2 high
    final = tower(["red", "green", "blue"], "large", -0.22, -0.025) + tower(["red", "green"], "small", 0.25, -0.025) \
        + [blk("blue", "small", 0.1, 0.1)]
    r = score("event2", final)
    assert r.score == 0 and r.max_score == 180
    assert "not on a tag" in r.breakdown[0].reason and "only 2 high" in r.breakdown[3].reason
    # a fourth block does not count
    r = score("event2", tower(["red", "green", "blue", "violet"], "large", 0.25, 0.275))
    assert r.score == 90 and r.max_score == 90 and r.success


def test_columns_follow_the_geometry():
    final = tower(["red", "green"], "large", 0.0, 0.2) + [blk("blue", "large", 0.1, 0.2, below=0.02)]
    assert columns(final) == [[0, 1]]  # the floating block is in no stack


def _line(colours, size, x0, y0, pitch, dy=None):
    return [blk(c, size, x0 + k * pitch, y0 + (dy[k] if dy else 0.0)) for k, c in enumerate(colours)]


ROYGBV = ["red", "orange", "yellow", "green", "blue", "violet"]


def test_event3_lines():
    good = _line(ROYGBV, "large", 0.05, -0.1, 0.05) + _line(ROYGBV[::-1], "small", -0.3, 0.2, 0.045)
    r = score("event3", good)
    assert r.success and r.score == 240
    # one large block 4 cm off the line -> the large line scores nothing; small untouched
    bent = _line(ROYGBV, "large", 0.05, -0.1, 0.05, dy=[0, 0, 0.045, 0, 0, 0]) + good[6:]
    r = score("event3", bent)
    assert r.score == 120 and "off the line" in r.breakdown[0].reason
    # too long (pitch 6 cm: 5 * 60 + 38 = 338 mm)
    r = score("event3", _line(ROYGBV, "large", 0.0, -0.1, 0.06))
    assert r.score == 0 and "long" in r.breakdown[0].reason
    # out of order
    swapped = _line(["red", "yellow", "orange", "green", "blue", "violet"], "large", 0.05, -0.1, 0.05)
    assert "order" in score("event3", swapped).breakdown[0].reason
    # a small block standing inside the large line
    mixed = _line(ROYGBV, "large", 0.05, -0.1, 0.05) + [blk("red", "small", 0.075, -0.1)]
    assert "stands in the large line" in score("event3", mixed).breakdown[0].reason


def test_event3_ignores_distractors():
    good = _line(ROYGBV, "large", 0.05, -0.1, 0.05)
    r = score("event3", good + [{"kind": "arch", "colour": "pink", "size": "large", "position": [0.0, 0.3, 0.038]}])
    assert r.success and r.max_score == 120


def test_event4_rainbow_stacks():
    perfect = tower(ROYGBV, "large", 0.14, -0.11) + tower(ROYGBV, "small", -0.14, -0.11)
    r = score("event4", perfect)
    assert r.success and r.score == 2 * 210 and r.max_score == 420
    # all on the board: each block is the first of its stack
    flat = [blk(c, "large", -0.25 + 0.08 * k, 0.2) for k, c in enumerate(ROYGBV)]
    r = score("event4", flat)
    assert r.score == 60 and r.max_score == 210
    # order break: red, orange, green, yellow -> yellow earns nothing, nor anything above it
    r = score("event4", tower(["red", "orange", "green", "yellow", "blue"], "large", 0.1, -0.1))
    assert [e.points for e in r.breakdown] == [10, 20, 30, 0, 0]
    # mixed sizes break the stack
    r = score("event4", tower(["red", "orange"], "large", 0.1, -0.1, sizes=["large", "small"]))
    assert [e.points for e in r.breakdown] == [10, 0] and "small block in a large stack" in r.breakdown[1].reason


def test_event4_max_with_repeated_colours():
    initial = [blk(c, "large", 0.1 * k, 0.2) for k, c in enumerate(["red", "red", "blue"])]
    assert score("event4", initial).max_score == 30 + 10  # (red, blue) + (red)


def test_bonus_and_names():
    final = tower(["red"] * 5, "large", 0.15, 0.0) + [blk("red", "large", 0.3, 0.2)]
    r = score("to the sky", final)
    assert r.score == 5 and r.max_score == 6
    d = r.to_dict()
    assert d["score"] == 5 and len(d["breakdown"]) == 6
    with pytest.raises(ArmbtError):
        score("event9", final)
