"""The contracts written as types: the envs the rollout loop drives (`SimEnvs`), the learners the
training loop trains (`Learner`), and the policies the runner builds (`Policy` / `SimplePolicy`)."""

from __future__ import annotations

import inspect

import pytest
from hydra.utils import get_object, instantiate

import roboreel
from roboreel.config import register_configs
from roboreel.policies.base import OBSERVATIONS, Policy, SimplePolicy
from roboreel.protocol.executors import watches_demo
from roboreel.protocol.gpu import GPUEnvs
from roboreel.protocol.simenvs import CPUEnvs, SimEnvs
from roboreel.sweeps import known_policies, trainable_policies
from roboreel.tasks.cameras import DEFAULT_CAMERAS as CAMERA_NAMES
from roboreel.training.learner import Learner
from tests.conftest import REPO, _composer, eval_overrides

register_configs()  # trainable_policies() composes every policy config at collection


def _methods(protocol) -> dict[str, inspect.Signature]:
    return {name: inspect.signature(getattr(protocol, name)) for name in dir(protocol)
            if not name.startswith("_") and callable(getattr(protocol, name))}


def _check_methods(cls, protocol) -> None:
    for name, wanted in _methods(protocol).items():
        assert callable(getattr(cls, name, None)), f"{cls.__name__} has no {name}"
        got = list(inspect.signature(getattr(cls, name)).parameters)
        assert got == list(wanted.parameters), f"{cls.__name__}.{name}{got}: the contract says {list(wanted.parameters)}"


@pytest.mark.parametrize("cls", [CPUEnvs, GPUEnvs])
def test_both_envs_classes_have_every_call_the_loop_makes(cls):
    _check_methods(cls, SimEnvs)


def test_an_envs_object_satisfies_the_protocol_and_a_partial_one_does_not():
    assert isinstance(CPUEnvs([], cameras=("front",)), SimEnvs)  # its data attributes are set by __init__

    class Partial:
        num_envs, cameras, sim_backend = 1, (), "physx_cpu"

        def step(self, actions):
            return {}

    assert not isinstance(Partial(), SimEnvs)


@pytest.mark.parametrize("name", trainable_policies())
def test_every_learner_satisfies_the_learner_contract(name):
    learner = instantiate(_composer("train")(f"policy={name}").policy.learner)
    assert isinstance(learner, Learner), name
    _check_methods(type(learner), Learner)
    h, w = learner.image_size
    assert isinstance(h, int) and isinstance(w, int) and set(learner.cameras) <= set(CAMERA_NAMES)


@pytest.mark.parametrize("name", known_policies())
def test_every_policy_config_names_a_policy_that_declares_what_it_reads(name, compose):
    cfg = compose(f"policy={name}")
    target = get_object(cfg.policy.model._target_)
    watches = watches_demo(cfg)
    assert isinstance(watches, bool)
    if inspect.isclass(target):
        assert issubclass(target, Policy | SimplePolicy), f"{name}: {target} is neither a Policy nor a SimplePolicy"
        assert set(target.observations) <= set(OBSERVATIONS), (name, target.observations)
        assert set(target.cameras) <= set(CAMERA_NAMES)


# Built without a simulator: everything whose build needs no checkpoint, no server and no env,
# plus the two tiny learned rows from the session's checkpoints.
BUILDABLE = ["random", "zero", "oracle", "seedo", "video_watcher", "vid_pi05_uniform", "expert_pi05"]


@pytest.mark.parametrize("name", BUILDABLE)
def test_every_policy_that_builds_without_a_simulator_keeps_the_contract(name, compose):
    extra = ["policy.backend=openpi"] if "pi05" in name else []  # served: connects only at setup
    _check_built(compose(f"policy={name}", *extra))


def test_the_tiny_learned_policies_keep_the_contract(tiny_learned, tmp_path):
    name, root, ckpts, _ = tiny_learned
    _check_built(_composer("config")(*eval_overrides(root, ckpts, tmp_path, policy=name)))


def _check_built(cfg) -> None:
    policy = instantiate(cfg.policy.model)
    assert isinstance(policy, Policy | SimplePolicy)
    assert policy.uses_demo == watches_demo(cfg), "watches() told the runner otherwise than the built policy"
    assert set(policy.observations) <= set(OBSERVATIONS) and set(policy.cameras) <= set(CAMERA_NAMES)
    if isinstance(policy, Policy):
        assert int(policy.history_steps) >= 1
        for method in ("setup", "reset", "act", "observe", "episode_info", "provenance", "close"):
            assert list(inspect.signature(getattr(policy, method)).parameters) == \
                list(inspect.signature(getattr(Policy, method)).parameters)[1:], method
    assert isinstance(policy.provenance(), dict)
    policy.close()


def _readme_block(first_line: str) -> str:
    """The README's fenced block that begins with `first_line`."""
    text = (REPO / "README.md").read_text()
    for block in text.split("```")[1::2]:
        body = block.split("\n", 1)[1] if "\n" in block else ""
        if body.startswith(first_line):
            return body
    raise AssertionError(f"README.md has no code block starting with {first_line!r}")


def test_the_readmes_own_policy_runs_as_written(tmp_path, monkeypatch, standin_data):
    """The README's 'Evaluate your policy' example, copied as it stands: its class and its config
    (found through Hydra's search path) run one real rollout and write a record."""
    package = tmp_path / "readme_mine"
    package.mkdir()
    (package / "__init__.py").write_text(_readme_block("# baselines/mine/__init__.py"))
    conf = tmp_path / "conf" / "policy"
    conf.mkdir(parents=True)
    (conf / "mine.yaml").write_text(_readme_block("# conf/policy/mine.yaml").replace("baselines.mine.", "readme_mine."))
    monkeypatch.syspath_prepend(str(tmp_path))
    cfg = _composer("config")("suite=ND", "task=pick_cube", "policy=mine", "eval.rollouts=1", "eval.progress_bar=false",
                              "task.max_episode_steps=5", "env.camera_width=64", "env.camera_height=64",
                              f"data.root={standin_data}", "demos.synth.width=64", "demos.synth.height=64",
                              "demos.synth.cameras=[front]", "demos.synth.depth=true",  # the session's demo 80
                              f"results_dir={tmp_path / 'runs'}", f"hydra.searchpath=[file://{tmp_path / 'conf'}]")
    roboreel.run(cfg)
    (line,) = (tmp_path / "runs/ND/mine/pick_cube/run0.jsonl").read_text().splitlines()
    assert '"policy": "mine"' in line and '"failure_reason": "timeout"' in line and '"demo_stand_in": true' in line
