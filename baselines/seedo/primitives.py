"""Task-agnostic pick-and-place primitives on the oracle's motion planning, from observations.

SeeDo executes a plan with primitives that see the scene only through the policy's
observations: the robot's joints and TCP pose (`proprio`) and every task object's pose
(`object_poses`), with the objects' sizes from the run's `EnvSpec.objects`. No task's solver
is called and no env is touched: the primitives plan with mplib (`roboreel.oracles.planner`,
screw motions first, RRT-Connect as the fallback) on an `ObservedPlanner`, whose joint state
is the last observation's.

* `pick X`: top-down grasp candidates chosen by what X is (a rim grasp on a bowl, a ring of
  grasps around a cup, across a lid's knob, across a box or toy's narrower side with the
  fingers pre-shaped), ranked by the oracle's cost; pre-grasp, descend, close; lift until X
  clears the tallest other object. A hand that closed on nothing, or an object left behind
  by the lift, ends the plan (`PrimitiveFailure`).
* `place_on Y` / `place_in Y`: carry X above Y and lower it until its bottom is just above
  where Y supports it (a cup nests in a cup, a container's floor, otherwise Y's top), into a
  free slot when Y already holds something; open, retreat. ``table``: the free table spot
  nearest X, clear of every task object.

Each generator yields 8-d pd_joint_pos chunks and is resumed after the chunk ran, with
`Scene` updated from the newest observation, so every phase plans from the live state.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np
import sapien

from roboreel.oracles.base import OracleFailure
from roboreel.oracles.bowl_in_plate import rim_candidates
from roboreel.oracles.grasps import Grasp, box_candidates, rank_grasps
from roboreel.oracles.open_lid import knob_candidates
from roboreel.oracles.planner import GRIPPER_CLOSED, GRIPPER_OPEN, hold_actions
from roboreel.oracles.sequential import (
    HAND_ABOVE_TCP,
    free_table_spot,
    gripper_for_width,
    ring_candidates,
)
from roboreel.oracles.templates import move
from roboreel.tasks.proprio import PROPRIO_LAYOUT
from roboreel.vlm.plan import TABLE, Step

EMPTY_HAND = 0.004   # m: both fingers' opening below which the hand closed on nothing
FINGER_CLEARANCE = 0.02  # pre-shaped opening beyond a box's width (clear of a basket's wall)
SLOT_OFFSET = 0.045  # m from a container's centre when it already holds something
SPOT_GAP = 0.03      # free space kept around an object put down on the table


class PrimitiveFailure(OracleFailure):
    """A primitive found no plan or lost the object (the plan ends; the rollout goes on)."""


@dataclass
class Scene:
    """What the primitives know: object sizes (fixed) and the newest observation (updated)."""

    specs: dict
    qpos: np.ndarray = field(default_factory=lambda: np.zeros(9))
    tcp: sapien.Pose = field(default_factory=sapien.Pose)
    poses: dict = field(default_factory=dict)

    def update(self, obs: dict) -> None:
        """Read one sub-env's observation (`proprio` (36,), `object_poses` {key: (7,)})."""
        proprio = np.asarray(obs["proprio"], dtype=np.float64)
        self.qpos = proprio[PROPRIO_LAYOUT["qpos"]]
        self.tcp = sapien.Pose(p=proprio[PROPRIO_LAYOUT["tcp_pos"]], q=proprio[PROPRIO_LAYOUT["tcp_quat"]])
        self.poses = {k: sapien.Pose(p=np.asarray(v[:3], float), q=np.asarray(v[3:7], float))
                      for k, v in obs["object_poses"].items()}

    def xy(self, name: str) -> np.ndarray:
        return np.asarray(self.poses[name].p[:2])

    def bottom(self, name: str) -> float:
        return float(self.poses[name].p[2]) - self.specs[name].rest_z

    def top(self, name: str) -> float:
        return self.bottom(name) + 2 * self.specs[name].half_size[2]

    def opening(self) -> float:
        return float(self.qpos[7] + self.qpos[8])


@dataclass
class ScriptedRun:
    """One sub-env's scripted episode: its scene view, its planner, the motion (a generator of chunks
    planned from the scene), the gripper it last commanded and the records' notes on it.

    `done_note` / `failure_note` name the `info` keys set when the motion is spent or fails.
    """

    scene: Scene
    planner: object
    motion: Iterator | None = None
    error: BaseException | None = None
    gripper: float = 1.0
    info: dict = field(default_factory=dict)
    done_note: str = "motion_done"
    failure_note: str = "motion_failure"

    def chunk(self, obs: dict, b: int) -> np.ndarray | BaseException:
        """The next chunk from row `b` of a batched observation; once the motion is spent or failed, one
        step holding the arm where it is; the episode's error (its `policy_error`) when it has one."""
        if self.error is not None:
            return self.error
        self.scene.update({"proprio": obs["proprio"][b], "object_poses": {k: v[b] for k, v in obs["object_poses"].items()}})
        self.planner.observe(self.scene.qpos)
        if self.motion is not None:
            try:
                chunk = next(self.motion)
                self.gripper = float(chunk[-1, 7])
                return chunk
            except StopIteration:
                self.motion, self.info[self.done_note] = None, True
            except OracleFailure as exc:
                self.motion, self.info[self.failure_note] = None, str(exc)
        return np.hstack([self.scene.qpos[:7], self.gripper]).astype(np.float32)[None]


def grasps_for(scene: Scene, name: str) -> tuple[list[Grasp], float]:
    """Top-down grasp candidates on object `name` by what it is, and the gripper's pre-shape."""
    spec, pose = scene.specs[name], scene.poses[name]
    ex = spec.extra
    if spec.name == "bowl":  # wider than the hand opens: across the wall, 3 cm below the rim
        wall = ex["radius"] - ex["inner_radius"]
        return rim_candidates(pose.p, scene.bottom(name), ex["radius"], wall, ex["rim_height"], 0.03,
                              phase=np.pi / 16), GRIPPER_OPEN
    if spec.name == "cup":  # near the rim, the palm clear of it
        height = min(max(0.06, ex["rim_height"] - HAND_ABOVE_TCP + 0.01), ex["rim_height"] - 0.005)
        radius = ex["bottom_radius"] + (ex["top_radius"] - ex["bottom_radius"]) * height / ex["rim_height"]
        return ring_candidates(pose.p[:2], scene.bottom(name) + height, 2 * radius), GRIPPER_OPEN
    if "knob_radius" in ex:  # a lid: across its knob
        return knob_candidates(pose, spec.half_size[2], depth=0.009), GRIPPER_OPEN
    depth = min(0.025, 2 * spec.half_size[2])
    out = box_candidates(pose.p, pose.q, spec.half_size, depth=depth, side=False)
    width = min((c.width for c in out), default=0.0)
    out = [c for c in out if c.width <= width + FINGER_CLEARANCE / 2]  # across the narrower side
    return out, gripper_for_width(width + FINGER_CLEARANCE)


def travel(scene: Scene, planner, pose: sapien.Pose, gripper: float, what: str) -> Iterator[np.ndarray]:
    """Reach `pose` from above: across at the current height (if higher), then straight down."""
    z = float(scene.tcp.p[2])
    if z - pose.p[2] > 0.01:
        yield move(planner, sapien.Pose(p=[*pose.p[:2], z], q=pose.q), gripper, f"{what} (travel)")
    yield move(planner, pose, gripper, what)


def clear_height(scene: Scene, name: str, clearance: float) -> float:
    """Where object `name`'s bottom clears every other task object's top by `clearance`."""
    others = [scene.top(k) for k in scene.poses if k != name]
    return max(others, default=0.0) + clearance


def pick(scene: Scene, planner, name: str, clearance: float = 0.04, min_lift: float = 0.08,
         standoff: float = 0.06, close_steps: int = 12) -> Iterator[np.ndarray]:
    """Grasp `name` top-down and lift it clear; returns (as the generator's value) the Grasp."""
    candidates, opening = grasps_for(scene, name)
    ranked = rank_grasps(candidates, scene.tcp.q, planner)
    if not ranked:
        raise PrimitiveFailure(f"pick {name}: no reachable grasp")
    grasp = ranked[0][1]
    yield from travel(scene, planner, sapien.Pose(p=grasp.pose.p - standoff * grasp.approach, q=grasp.pose.q),
                      opening, f"pick {name}: pre-grasp")
    descend = move(planner, grasp.pose, opening, f"pick {name}: grasp", screw_only=True)
    yield descend
    yield hold_actions(descend[-1, :7], GRIPPER_CLOSED, close_steps)
    if scene.opening() < EMPTY_HAND:
        raise PrimitiveFailure(f"pick {name}: the hand closed on nothing")
    start_z = float(scene.poses[name].p[2])
    rise = max(min_lift, clear_height(scene, name, clearance) - scene.bottom(name))
    tcp = scene.tcp
    yield move(planner, sapien.Pose(p=tcp.p + [0, 0, rise], q=tcp.q), GRIPPER_CLOSED, f"pick {name}: lift")
    if scene.opening() < EMPTY_HAND or float(scene.poses[name].p[2]) < start_z + rise / 2:
        raise PrimitiveFailure(f"pick {name}: it slipped out of the hand during the lift")
    return grasp


def _inside(scene: Scene, name: str, container: str) -> bool:
    spec = scene.specs[container]
    radius = spec.extra.get("inner_radius", spec.footprint_radius)
    return (np.linalg.norm(scene.xy(name) - scene.xy(container)) < radius
            and scene.bottom(name) > scene.bottom(container) - 0.01)


def _unit(v: np.ndarray, fallback=(1.0, 0.0)) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-6 else np.asarray(fallback, float)


def support_target(scene: Scene, held: str, target: str, start_xy: np.ndarray, drop: float) -> np.ndarray:
    """(x, y, bottom z) where `held` goes on / in object `target`."""
    spec, held_spec = scene.specs[target], scene.specs[held]
    centre = scene.xy(target)
    if spec.name == "cup" and held_spec.name == "cup":
        return np.r_[centre, scene.bottom(target) + held_spec.extra["nest_height"] + drop]
    if "floor_height" not in spec.extra:
        return np.r_[centre, scene.top(target) + drop]
    inner = spec.extra.get("inner_radius", spec.footprint_radius)
    inside = [k for k in scene.poses if k not in (held, target) and _inside(scene, k, target)]
    xy = centre
    if inner - held_spec.footprint_radius > SLOT_OFFSET:  # room for two: beside what is there
        away = (centre - np.mean([scene.xy(k) for k in inside], axis=0)) if inside else (start_xy - centre)
        xy = centre + SLOT_OFFSET * _unit(away)
    return np.r_[xy, scene.bottom(target) + spec.extra["floor_height"] + drop]


def table_target(scene: Scene, held: str, start_xy: np.ndarray, drop: float) -> np.ndarray:
    """(x, y, bottom z) of the free table spot nearest where `held` was, clear of every object."""
    fp = scene.specs[held].footprint_radius
    under = [k for k in scene.poses if k != held
             and np.linalg.norm(scene.xy(k) - start_xy) < scene.specs[k].footprint_radius]
    centre = scene.xy(under[0]) if under else start_xy
    ring = (scene.specs[under[0]].footprint_radius if under else 0.0) + fp + SPOT_GAP
    avoid = [(scene.xy(k), scene.specs[k].footprint_radius + SPOT_GAP) for k in scene.poses if k != held]
    try:
        spot = free_table_spot(start_xy, centre, [ring + 0.005, ring + 0.055, ring + 0.105], avoid, fp)
    except OracleFailure as e:
        raise PrimitiveFailure(f"place {held} on the table: {e}") from None
    return np.r_[spot, drop]


def place(scene: Scene, planner, held: str, step: Step, grasp: Grasp, start_xy: np.ndarray,
          drop: float = 0.01, release_steps: int = 8) -> Iterator[np.ndarray]:
    """Carry `held` to `step.target`, lower it, release it and retreat straight up."""
    where = (table_target(scene, held, start_xy, drop) if step.target == TABLE
             else support_target(scene, held, step.target, start_xy, drop))
    spec = scene.specs[held]
    release = GRIPPER_OPEN if spec.name in ("bowl", "cup") or "knob_radius" in spec.extra \
        else gripper_for_width(grasp.width + FINGER_CLEARANCE)
    tcp_target = np.r_[where[:2], where[2] + spec.rest_z] + (scene.tcp.p - scene.poses[held].p)
    q = scene.tcp.q
    pre = max(0.04, scene.bottom(held) - where[2])
    yield move(planner, sapien.Pose(p=tcp_target + [0, 0, pre], q=q), GRIPPER_CLOSED, f"{step}: transport")
    lower = move(planner, sapien.Pose(p=tcp_target, q=q), GRIPPER_CLOSED, f"{step}: lower")
    yield lower
    yield hold_actions(lower[-1, :7], release, release_steps)
    tcp = scene.tcp
    yield move(planner, sapien.Pose(p=tcp.p + [0, 0, pre], q=tcp.q), release, f"{step}: retreat", screw_only=True)


def execute(scene: Scene, planner, steps: Sequence[Step]) -> Iterator[np.ndarray]:
    """Run a checked plan step by step (`baselines.seedo.plan.check_plan`)."""
    held = grasp = start_xy = None
    for step in steps:
        if step.action == "pick":
            held, start_xy = step.target, scene.xy(step.target).copy()
            grasp = yield from pick(scene, planner, held)
        else:
            yield from place(scene, planner, held, step, grasp, start_xy)
            held = None

