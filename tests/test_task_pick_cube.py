"""pick_cube's success predicate on hand-placed states."""

from __future__ import annotations

import sapien
import torch

from roboreel.tasks import make_env


def _lift_to(env, height_of_bottom):
    cube = env.unwrapped.cube
    half = env.unwrapped.cube_spec.half_size[2]
    cube.set_pose(sapien.Pose(p=[0.0, 0.0, half + height_of_bottom]))
    return env.unwrapped.evaluate()


def test_cube_4cm_up_succeeds_and_2cm_does_not():
    env = make_env("pick_cube", env_kwargs={"require_grasp": False})
    env.reset(seed=0)
    assert bool(_lift_to(env, 0.04)["success"])
    assert not bool(_lift_to(env, 0.02)["success"])
    info = _lift_to(env, 0.0)
    assert not bool(info["success"]) and abs(float(info["lift"])) < 1e-6
    env.close()


def test_threshold_is_a_config_value():
    env = make_env("pick_cube", env_kwargs={"lift_height": 0.05, "require_grasp": False})
    env.reset(seed=0)
    assert not bool(_lift_to(env, 0.04)["success"])
    env.close()


def test_a_cube_in_the_air_but_not_held_is_not_lifted():
    env = make_env("pick_cube")
    env.reset(seed=0)
    info = _lift_to(env, 0.04)
    assert not bool(info["grasped"]) and not bool(info["success"])
    env.close()


def test_the_force_first_grasp_check_answers_as_maniskills(monkeypatch):
    """`robot.ForceFirstGraspCheck` (contact forces first, read in one pass) gives ManiSkill's
    `Panda.is_grasping` answer, and ManiSkill's contact forces bit for bit, on every step of an
    oracle pick, grasping steps and free ones alike, the contacts held for the evaluation where
    `evaluate` asks (read once per step, however many objects it asks about)."""
    from mani_skill.agents.robots.panda.panda import Panda

    from roboreel.oracles import SOLVERS, PandaPlanner, run_solver

    env = make_env("pick_cube", criterion="strict")
    env.reset(seed=5_000_000, options=dict(reconfigure=True))
    agent, answers = env.unwrapped.agent, []
    ours = type(agent).is_grasping

    def both(obj, *args, **kwargs):
        mine, theirs = ours(agent, obj, *args, **kwargs), Panda.is_grasping(agent, obj, *args, **kwargs)
        held, agent._held = agent._held, None  # the contacts read afresh, as outside an evaluate
        fresh = agent._finger_forces(obj)
        agent._held = held
        scene_forces = [agent.scene.get_pairwise_contact_forces(f, obj) for f in (agent.finger1_link, agent.finger2_link)]
        for forces in (agent._finger_forces(obj), fresh):
            assert all(torch.equal(a, b) for a, b in zip(forces, scene_forces, strict=True))
        answers.append((mine.tolist(), theirs.tolist(), held is not None))
        return mine

    monkeypatch.setattr(agent, "is_grasping", both)
    assert bool(run_solver(env, SOLVERS.get("pick_cube"), PandaPlanner(env.unwrapped))["success"])
    env.close()
    assert all(mine == theirs for mine, theirs, _ in answers)
    grasped = sum(theirs[0] for _, theirs, _ in answers)
    assert all(held for _, _, held in answers)  # evaluate asks inside `contacts_held`
    assert 0 < grasped < len(answers), (grasped, len(answers))


def test_the_grasp_checks_angle_test_is_maniskills_on_forces_from_any_direction(monkeypatch):
    """Where both fingers push, the contact angles decide: the same forces, from any direction and
    of either size, get ManiSkill's answer (a closed hand pressed onto a cube's top pushes with
    both fingers at 90 degrees to their opening direction: not a grasp)."""
    from mani_skill.agents.robots.panda.panda import Panda

    env = make_env("pick_cube")
    env.reset(seed=0)
    agent, cube = env.unwrapped.agent, env.unwrapped.cube
    gen = torch.Generator().manual_seed(0)
    answers = []
    for _ in range(200):
        forces = tuple(torch.randn(1, 3, generator=gen) * torch.rand(1, generator=gen) * 2.0 for _ in range(2))
        monkeypatch.setattr(agent, "_finger_forces", lambda obj, f=forces: f)
        monkeypatch.setattr(agent.scene, "get_pairwise_contact_forces",
                            lambda link, obj, f=forces: f[0] if link is agent.finger1_link else f[1])
        mine, theirs = type(agent).is_grasping(agent, cube), Panda.is_grasping(agent, cube)
        answers.append((bool(mine), bool(theirs)))
    env.close()
    assert all(mine == theirs for mine, theirs in answers)
    assert 10 < sum(theirs for _, theirs in answers) < 190  # grasps and pushes at a wide angle both met
