"""Four injected reality-gap cases, as profile files (examples/realism/): each run either
succeeds or fails with a true reason -- never a tree SUCCESS with the goal unmet."""

from __future__ import annotations

from pathlib import Path

import pytest

from armbt.trials.run import run_trial

ROOT = Path(__file__).resolve().parents[2]
PROFILES = sorted((ROOT / "examples" / "realism").glob("*.yaml"))


@pytest.mark.sim
@pytest.mark.parametrize("profile", PROFILES, ids=lambda p: p.stem)
def test_an_injected_error_never_ends_in_a_false_success(profile):
    from armbt.drivers.sim.realism import load_profile

    arm_errors = load_profile(profile).joints != load_profile(profile).joints.__class__()
    summary = run_trial(str(ROOT / "trees" / "event1.yaml"), scene="event1-l1", seed=101, handle_sigint=False,
                        backend_options={"realism": str(profile)}, arm_calibration="auto" if arm_errors else None)
    assert not (summary["status"] == "SUCCESS" and not summary["goal_met"]), summary
    # with the arm calibrated (where its joints err) and vision that survives the camera's errors, each of
    # them is a success
    assert summary["success"], (summary["status"], summary.get("reason"), summary.get("failures"))


@pytest.mark.sim
def test_a_blind_camera_fails_with_the_reason_instead_of_reporting_the_board_clear(tmp_path):
    """Colour gain so wrong nothing reads as a block: the run must not say SUCCESS (it did, score 0)."""
    profile = tmp_path / "blind.yaml"
    profile.write_text("camera: {colour_gain: 0.5}\n")
    for seed in (100,):
        summary = run_trial(str(ROOT / "trees" / "event1.yaml"), scene="event1-l1", seed=seed,
                            handle_sigint=False, backend_options={"realism": str(profile)})
        assert not (summary["status"] == "SUCCESS" and not summary["goal_met"]), (seed, summary["score"])


@pytest.mark.sim
def test_a_placed_block_is_let_go_of_under_typical_errors():
    """event1-l1 seed 19 under the typical profile: a scene where the third block's release can leave the
    fingers stuck shut on it (the pads' anchored contacts outliving their anchors), and the arm would lift it
    again and drop it off the board during the look aside. The fingers must part, and the run score full marks."""
    summary = run_trial(str(ROOT / "trees" / "event1.yaml"), scene="event1-l1", seed=19, handle_sigint=False,
                        backend_options={"realism": "typical"}, arm_calibration="auto")
    assert summary["success"] and summary["score"] == 90, (summary["status"], summary["score"], summary.get("failures"))
    assert summary["drops"] == 0
