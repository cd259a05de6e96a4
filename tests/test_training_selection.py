"""Each suite trains on the data SPEC section 5 names."""

from __future__ import annotations

import pytest

from roboreel.demos.layout import DemoDataError
from roboreel.protocol.training import open_training_demos, training_selection


@pytest.mark.parametrize(
    "suite, condition, n_ids, keypoints, robot",
    [("ND", "ND", 80, False, "ND"), ("WD", "WD", 80, False, "WD"), ("ED", "ND", 80, False, "ND"),
     ("PD", "PD", 100, True, None)],
)
def test_suite_selects_its_training_data(compose, tmp_path, suite, condition, n_ids, keypoints, robot):
    cfg = compose(f"suite={suite}")
    sel = training_selection(cfg.suite, "pick_cube", tmp_path)
    assert sel.condition == condition and len(sel.human_ids) == n_ids and sel.needs_keypoints is keypoints
    assert max(sel.human_ids) == n_ids - 1  # never an evaluation video (80-99) for ND/WD/ED
    assert sel.robot_dir == (None if robot is None else tmp_path / "robot" / "pick_cube" / robot)


def test_missing_training_demos_are_listed(compose, tmp_path):
    sel = training_selection(compose("suite=ND").suite, "pick_cube", tmp_path)
    with pytest.raises(DemoDataError, match="80 of 80 demos missing: ids 0-79"):
        open_training_demos(sel, "pick_cube")
