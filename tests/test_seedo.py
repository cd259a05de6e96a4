"""SeeDo: plans parsed and checked, bad replies recorded per rollout, a real cell on bowl_in_plate."""

from __future__ import annotations

import json

import numpy as np
import pytest

import roboreel
from baselines.seedo.plan import PlanError, check_plan
from roboreel.vlm import FakeEndpoint, Reply, VLMAnswerError, parse_plan
from roboreel.vlm.plan import Step, parse_steps

OBJECTS = ["bowl", "plate"]


def plan_json(*steps: str) -> str:
    return json.dumps({"plan": [dict(zip(("action", "object"), s.split(), strict=True)) for s in steps]})


GOOD = plan_json("pick bowl", "place_on plate")
SWAPPED = plan_json("pick plate", "place_on bowl")


def test_a_fenced_json_plan_parses_into_steps():
    text = f"<think>the person moves the bowl</think>\n```json\n{GOOD}\n```"
    assert parse_plan(text, OBJECTS) == (Step("pick", "bowl"), Step("place_on", "plate"))
    assert parse_steps(["pick bowl", "place_on plate"], OBJECTS) == parse_plan(GOOD, OBJECTS)


@pytest.mark.parametrize("text, says", [
    ("Pick up the bowl, then put it on the plate.", "not JSON"),
    ('{"plan": []}', "no steps"),
    (plan_json("pick spoon", "place_on plate"), "unknown object 'spoon'"),
    (plan_json("grasp bowl"), "unknown action 'grasp'"),
])
def test_bad_answers_are_rejected_naming_the_problem(text, says):
    with pytest.raises(VLMAnswerError, match=says):
        parse_plan(text, OBJECTS)


class _Spec:
    def __init__(self, **extra):
        self.extra = extra


SCENE = {"bowl": _Spec(floor_height=0.006), "plate": _Spec(floor_height=0.006), "cube": _Spec()}


@pytest.mark.parametrize("steps, says", [
    (["place_on plate"], "nothing is held"),
    (["pick bowl", "pick plate"], "still holds bowl"),
    (["pick bowl"], "ends holding bowl"),
    (["pick bowl", "place_on bowl"], "on itself"),
    (["pick bowl", "place_in cube"], "cannot hold anything"),
    (["pick table"], "cannot be picked"),
])
def test_impossible_orders_are_plan_errors_quoting_the_plan(steps, says):
    plan = parse_steps(steps, list(SCENE))
    with pytest.raises(PlanError, match=says) as err:
        check_plan(plan, SCENE)
    assert "plan: " + "; ".join(steps) in str(err.value) or not plan


@pytest.fixture(scope="module")
def bowl_demos(tmp_path_factory):
    """Stand-in bowl_in_plate ND evaluation videos 80-82 (64x64, front camera)."""
    from roboreel.demos.synth import synthesize

    root = tmp_path_factory.mktemp("bowl")
    synthesize(root / "human", "bowl_in_plate", "ND", [80, 81, 82], width=64, height=64, cameras=("front",),
               depth=False, log=None)
    return root


def test_a_cell_with_plans_from_the_endpoint(bowl_demos, compose, tmp_path):
    """Video 80's plan succeeds from its bank entry, video 81's swapped plan executes and fails,
    video 82's answer is not JSON: a recorded policy_error with the reason, and the run goes on.
    The plans of 80 and 81 come from the cache python -m roboreel.vlm plan filled ahead."""
    from roboreel.vlm.__main__ import main as vlm_main

    with FakeEndpoint([Reply(GOOD), Reply(SWAPPED), Reply("I would pick up the bowl.")], lifetime_s=600) as fake:
        assert vlm_main(["plan", "suite=ND", "task=bowl_in_plate", "split=eval", "ids=80-81", f"data.root={bowl_demos}",
                         f"vlm.endpoint.base_url={fake.url}", f"vlm.cache_dir={tmp_path / 'vlm'}"]) == 0
        assert len(fake.requests) == 2
        cfg = compose("suite=ND", "task=bowl_in_plate", "policy=seedo", f"data.root={bowl_demos}",
                      "demos.synth.width=64", "demos.synth.height=64", "demos.synth.cameras=[front]", "demos.synth.depth=false",
                      "eval.rollouts=3", f"results_dir={tmp_path}", "eval.progress_bar=false",
                      f"vlm.endpoint.base_url={fake.url}", f"vlm.cache_dir={tmp_path / 'vlm'}")
        roboreel.run(cfg)
    recs = [json.loads(x) for x in (tmp_path / "ND/seedo/bowl_in_plate/run0.jsonl").read_text().splitlines()]
    good, swapped, prose = recs
    assert [r["demo_id"] for r in recs] == [80, 81, 82] and len(fake.requests) == 3
    assert good["success"] and good["policy_info"]["plan"] == "pick bowl; place_on plate"
    assert not swapped["success"] and swapped["failure_reason"] == "timeout"
    assert swapped["policy_info"]["plan"] == "pick plate; place_on bowl" and "plate" in swapped["policy_info"]["primitive_failure"]
    assert prose["failure_reason"] == "policy_error" and "not JSON" in prose["error"]
    assert "plan_error" in prose["policy_info"]


@pytest.mark.parametrize("reply, says", [
    ('{"plan": []}', "no steps"),
    (plan_json("pick bowl", "place_on plate"), "unknown object 'bowl'"),
    (plan_json("place_on table"), "nothing is held"),
])
def test_each_bad_reply_fails_its_own_rollout_alone(reply, says, standin_data, tmp_path):
    """Sub-env 1's bad plan is its own policy_error (quoted in policy_info); sub-env 0 acts."""
    from baselines.seedo import SeeDoPolicy
    from roboreel.demos.dataset import DemoDataset
    from roboreel.policies.base import Episode
    from roboreel.protocol.simenvs import CPUEnvs, object_poses
    from roboreel.tasks import make_env
    from roboreel.vlm import PlanWriter, VLMClient

    envs = CPUEnvs([make_env("pick_cube"), make_env("pick_cube")])
    try:
        for e in envs.envs:
            e.reset(seed=0)
        spec = envs.spec("pick_cube", 20)
        demos = DemoDataset(standin_data / "human", "pick_cube", "ND", split=[80, 81])
        good = plan_json("pick cube", "place_on table")
        with FakeEndpoint([Reply(good), Reply(reply)], lifetime_s=60) as fake:
            writer = PlanWriter(VLMClient(base_url=fake.url, model="fake"), cache_dir=str(tmp_path))
            policy = SeeDoPolicy(plans=writer)
            policy.setup(spec)
            episodes = [Episode("pick_cube", "", demos[k], spec.action_space(), 0) for k in (80, 81)]
            policy.reset(episodes, np.arange(2))
        obs = envs.observe([0, 1], policy.observations, np.stack([envs.qpos_action(i) for i in (0, 1)]))
        assert set(obs["object_poses"]) == set(object_poses(envs.unwrapped(0)))
        first, second = policy.act(obs, np.arange(2))
        assert first.ndim == 2 and first.shape[1] == 8 and np.isfinite(first).all()
        assert isinstance(second, Exception) and says in str(second)
        info = policy.episode_info(np.arange(2))
        assert info[0]["plan"] == "pick cube; place_on table" and says in info[1]["plan_error"]
    finally:
        envs.close()


def test_seedo_state_is_per_sub_env(standin_data, compose, tmp_path):
    """The batched contract's policy-isolation check: sub-env 0's rollout is the same whatever
    sub-env 1 was shown (here: a prose answer, then a plan that differs from sub-env 0's)."""
    from tests.conftest import eval_overrides, sub_env0_outcomes

    mine = plan_json("pick cube", "place_on table")
    other = json.dumps({"plan": [{"action": "pick", "object": "cube"}, {"action": "place_on", "object": "table"}],
                        "note": "another answer"})
    with FakeEndpoint([Reply(mine), Reply("no JSON here"), Reply(other)], lifetime_s=120) as fake:
        cfg = compose(*eval_overrides(standin_data, tmp_path, tmp_path, "task.max_episode_steps=40", policy="seedo"),
                      f"vlm.endpoint.base_url={fake.url}", f"vlm.cache_dir={tmp_path / 'vlm'}")
        a, b = sub_env0_outcomes(cfg, standin_data)
    assert len(fake.requests) == 3  # sub-env 0's plan asked once, then read from the cache
    assert a.error is None and a.policy_info["plan"] == "pick cube; place_on table"
    assert a.action_sha256 == b.action_sha256 and a.final_state_sha256 == b.final_state_sha256
