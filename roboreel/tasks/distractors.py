"""The distractor mixin composed into every RoboReel env.

With `distract=True` each episode adds 1-2 kinematic distractors drawn from a pool of 5
(banana, bowl, mouse box, orange, soda can), placed by rejection sampling at least
`clearance` (25 cm) in xy from every task object, and only where the front camera sees
them whole and the resting arm does not hide them (a distractor the policy cannot see
distracts nobody; version 1 put most of them outside the image). Kinematic, so they never push a task
object and exact state replay is kept (dynamic extra actors were measured to break it).
Identities are drawn from the episode RNG at scene load, or forced with
`distractor_names` (a reset option or constructor argument) so that a recorded
`state_dict` reproduces the same clutter.

On the GPU simulation every sub-scene is loaded once, so each gets its own clutter at load
time from the reset option `distractor_scenes` (one name list a sub-scene, the bank entries'
of the wave): slot k is one actor `distractor_k` merged over the sub-scenes (ManiSkill's way
to batch what differs between sub-scenes, as its PickSingleYCB does), and a sub-scene with
fewer distractors holds an inert stand-in in that slot (`PARKED_STATE`), so every slot's
state has one row a sub-scene. The same path runs on one CPU sub-env (tested against the
per-episode build).
"""

from __future__ import annotations

import numpy as np
import sapien

from roboreel.tasks.layout_error import LayoutError

# Bumped by hand whenever the placement rule changes: distracted banks record it, and a
# bank made under another version is stale (clean banks are untouched by a bump).
DISTRACTOR_VERSION = 2
# Where candidates are drawn (x, y on the table); `_in_view` then keeps the visible ones.
DISTRACTOR_REGION = ((-0.42, 0.25), (-0.40, 0.40))
# The resting arm stands over the table's back centre and hides it from the front camera.
ARM_SHADOW = ((-0.70, -0.12), (-0.17, 0.17))
VIEW_MARGIN = 0.04  # fraction of the image kept free at every border
# A stand-in's state (pose p, q wxyz, linear and angular velocity): far under the floor, at rest.
PARKED_STATE = np.array([0.0, 0.0, -10.0, 1.0, 0.0, 0.0, 0.0, 0, 0, 0, 0, 0, 0], dtype=np.float32)


def slot_name(k: int) -> str:
    """The actor name of distractor slot k, the same on the CPU and the GPU (state key `actors/<name>`)."""
    return f"distractor_{k}"


class DistractorMixin:
    """Adds and places distractors; the env supplies `_task_footprints()`."""

    distract: bool = False
    distractor_clearance: float = 0.25
    distractor_counts: tuple[int, int] = (1, 2)

    def _init_distractors(self, distract: bool, distractor_names=None, clearance: float = 0.25):
        self.distract = bool(distract)
        self.distractor_clearance = clearance
        self._forced_distractor_names = list(distractor_names) if distractor_names else None
        self.distractors: list = []
        self.distractor_names: list[str] = []
        self.distractor_scenes: list[list[str]] | None = None  # per sub-scene, when built so

    def _choose_distractor_names(self, options: dict) -> list[str]:
        from roboreel.assets import DISTRACTOR_POOL

        forced = options.get("distractor_names") or self._forced_distractor_names
        if forced is not None:
            _check_pool(forced)
            return list(forced)
        rng = self._episode_rng
        lo, hi = self.distractor_counts
        n = int(rng.randint(lo, hi + 1))
        return [str(x) for x in rng.choice(DISTRACTOR_POOL, size=n, replace=False)]

    def _load_distractors(self, options: dict) -> None:
        """Build this episode's distractors (called while the scene is being loaded)."""
        self.distractors, self.distractor_names, self.distractor_scenes = [], [], None
        if not self.distract:
            return
        scenes = options.get("distractor_scenes")
        if scenes is not None or self.num_envs > 1:
            # Without the wave's names (the GPU env's first load, at construction) the sub-scenes stay
            # bare: the clutter is built when the entries are restored.
            self._load_distractors_per_scene(scenes or [[] for _ in range(self.num_envs)],
                                             int(options.get("distractor_slots", 0)))
            return
        from roboreel.assets import build_distractor

        for i, kind in enumerate(self._choose_distractor_names(options)):
            built = build_distractor(self.scene, kind, name=slot_name(i))
            self.distractors.append(built)
            self.distractor_names.append(kind)

    def _load_distractors_per_scene(self, scenes: list, slots: int = 0) -> None:
        """Sub-scene i's distractors are `scenes[i]`; at least `slots` slots (stand-ins fill the rest)."""
        from mani_skill.utils.structs import Actor

        from roboreel.assets import build_distractor
        from roboreel.assets.spec import BuiltAsset

        if len(scenes) != self.num_envs:
            raise ValueError(f"distractor_scenes names {len(scenes)} sub-scenes; this env has {self.num_envs}")
        _check_pool([k for names in scenes for k in names])
        self.distractor_scenes = [list(names) for names in scenes]
        self.distractor_names = list(scenes[0]) if self.num_envs == 1 else []
        for k in range(max([slots, *map(len, scenes)])):
            parts = []
            for i, names in enumerate(scenes):
                sub = _SubScene(self.scene, i)
                if k < len(names):
                    built = build_distractor(sub, names[k], name=f"{slot_name(k)}-{i}")
                else:
                    built = build_stand_in(sub, name=f"{slot_name(k)}-{i}-stand-in")
                self.remove_from_state_dict_registry(built.entity)
                parts.append(built)
            merged = Actor.merge([b.entity for b in parts], name=slot_name(k))
            self.add_to_state_dict_registry(merged)
            # (sub-scene 0's spec: the spec is read only by the placement and the oracles, which run on one sub-env)
            self.distractors.append(BuiltAsset(entity=merged, spec=parts[0].spec))

    def _place_distractors(self, max_tries: int = 2000) -> None:
        """Rejection-sample each distractor's xy away from every task object and each other."""
        if not self.distractors:
            return
        if self.distractor_scenes is not None:
            raise ValueError("distractors built per sub-scene are placed by the bank entries' states: reset with "
                             "options reset_to_env_states (roboreel.banks.restore), not from a seed")
        rng = self._episode_rng
        taken = [(np.asarray(xy, float), r) for xy, r in self._task_footprints()]
        (x0, x1), (y0, y1) = DISTRACTOR_REGION
        for built in self.distractors:
            r = built.spec.footprint_radius
            for _ in range(max_tries):
                xy = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1)])
                if not (self._in_view(xy, 0.5 * r, built.spec.rest_z) and _outside(xy, ARM_SHADOW)):
                    continue
                # 25 cm between centres (the paper), and never on a large object's footprint.
                if all(np.linalg.norm(xy - c) >= max(self.distractor_clearance, rc + r + 0.02) for c, rc in taken):
                    break
            else:
                raise LayoutError(f"no place for distractor {built.spec.name} with the required clearance")
            yaw = rng.uniform(-np.pi, np.pi)
            q = _yaw_quat(yaw, built.spec.upright_q)
            built.entity.set_pose(sapien.Pose(p=[xy[0], xy[1], built.spec.rest_z], q=q))
            taken.append((xy, built.spec.footprint_radius))

    def _in_view(self, xy, radius: float, z: float) -> bool:
        """Whether a disc of `radius` at `xy` lies inside the front image, square-cropped.

        The square crop is the narrowest view any resolution gives (fovx >= fovy when
        width >= height), and using it keeps the layout independent of the render size.
        """
        from roboreel.tasks.cameras import intrinsics, look_at_matrix, project

        spec = self.cameras["front"]
        angles = np.linspace(0, 2 * np.pi, 8, endpoint=False)
        rim = np.stack([xy[0] + radius * np.cos(angles), xy[1] + radius * np.sin(angles), np.full(8, z)], 1)
        uv = project(rim, look_at_matrix(spec), intrinsics(100, 100, spec.fovy_deg)) / 100.0
        return bool(((uv >= VIEW_MARGIN) & (uv <= 1 - VIEW_MARGIN)).all())


def _check_pool(names) -> None:
    from roboreel.assets import DISTRACTOR_POOL

    unknown = sorted(set(names) - set(DISTRACTOR_POOL))
    if unknown:
        raise ValueError(f"unknown distractors {unknown}; the pool is {list(DISTRACTOR_POOL)}")


class _SubScene:
    """The scene as an asset builder sees it, building in sub-scene `i` only."""

    def __init__(self, scene, i: int):
        self._scene, self._i = scene, int(i)

    def create_actor_builder(self):
        return self._scene.create_actor_builder().set_scene_idxs([self._i])

    def __getattr__(self, name):
        return getattr(self._scene, name)


def build_stand_in(scene, name: str):
    """What holds a distractor slot in a sub-scene with fewer distractors: kinematic, nothing to collide
    with, a speck of a visual parked under the floor (`PARKED_STATE`). Not in the env's hidden objects:
    on the GPU, ManiSkill hides one by moving it away and back at every camera capture."""
    from roboreel.assets.spec import AssetSpec, BuiltAsset

    builder = scene.create_actor_builder()
    builder.add_sphere_visual(radius=1e-3)
    builder.initial_pose = sapien.Pose(p=PARKED_STATE[:3].tolist(), q=PARKED_STATE[3:7].tolist())
    builder.set_physx_body_type("kinematic")
    spec = AssetSpec(name="stand_in", half_size=(1e-3,) * 3, footprint_radius=0.0, rest_z=float(PARKED_STATE[2]))
    return BuiltAsset(entity=builder.build(name=name), spec=spec)


def _outside(xy, box) -> bool:
    (x0, x1), (y0, y1) = box
    return not (x0 <= xy[0] <= x1 and y0 <= xy[1] <= y1)


def _yaw_quat(yaw: float, upright_q) -> list[float]:
    """Compose a rotation about world z with the asset's upright orientation (wxyz)."""
    from transforms3d.quaternions import qmult

    return list(qmult([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)], list(upright_q)))
