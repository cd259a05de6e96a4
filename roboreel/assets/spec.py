"""What every asset builder returns: the built entity and its spawn geometry.

Conventions shared by every builder in this package:

* Table top is z = 0; the world is z-up.
* Rigid objects built procedurally have their origin at the centre of their axis-aligned
  bounding box in the upright pose, so ``rest_z == half_size[2]`` and ``upright_q`` is
  the identity. Real-file assets keep the file's origin; ``rest_z`` is then computed.
* Articulations (cabinet, toaster) have their origin at the centre of the body box
  (without handles / lever), their front (handles, lever) faces local -x.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import sapien

if TYPE_CHECKING:
    from mani_skill.utils.structs import Actor, Articulation

BODY_TYPES = ("dynamic", "kinematic", "static")


@dataclass(frozen=True)
class AssetSpec:
    """Spawn geometry of an asset, the content of the paper's ``orientation_result.json``.

    Attributes:
        name: Asset name (the builder's kind, e.g. ``"bowl"``).
        half_size: Axis-aligned half extents in the upright orientation, metres.
        footprint_radius: Radius of the xy circle around the origin that covers the object.
        upright_q: wxyz quaternion that makes the object stand upright.
        rest_z: z of the origin when resting upright on the table (defaults to half_size z).
        extra: Task-specific geometry (rim height, drawer joints, lever range, ...).
    """

    name: str
    half_size: tuple[float, float, float]
    footprint_radius: float
    upright_q: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    rest_z: float | None = None
    extra: dict = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "half_size", tuple(float(v) for v in self.half_size))
        object.__setattr__(self, "upright_q", tuple(float(v) for v in self.upright_q))
        if self.rest_z is None:
            object.__setattr__(self, "rest_z", self.half_size[2])

    def resting_pose(self, x: float = 0.0, y: float = 0.0) -> sapien.Pose:
        """Pose that rests the object upright on the table at (x, y)."""
        return sapien.Pose(p=[x, y, self.rest_z], q=list(self.upright_q))


@dataclass
class BuiltAsset:
    """A built asset: the ManiSkill entity and the geometry a spawner / task needs.

    Attributes:
        entity: The ManiSkill ``Actor`` or ``Articulation``.
        spec: The asset's ``AssetSpec``.
    """

    entity: Actor | Articulation
    spec: AssetSpec


def as_pose(pose: Any, spec: AssetSpec):
    """Turn a user's initial pose into one a ManiSkill builder accepts.

    Accepts None (rest upright at the world origin), ``[x, y]`` (rest upright at (x, y): the
    builder knows ``rest_z`` before the caller does), ``[x, y, z]`` (upright at that point),
    ``[x, y, z, qw, qx, qy, qz]``, a ``sapien.Pose`` or a (possibly batched) ManiSkill
    ``Pose`` (kept as is, so GPU-parallel scenes get one pose per sub-scene).
    ManiSkill resets every object to this pose when the scene is set up, so objects that
    overlap here collide on the first step unless the task moves them first.
    """
    if pose is None:
        return spec.resting_pose()
    if isinstance(pose, sapien.Pose) or hasattr(pose, "raw_pose"):
        return pose
    p = [float(v) for v in pose]
    if len(p) == 2:
        return spec.resting_pose(*p)
    if len(p) not in (3, 7):
        raise ValueError(f"initial_pose as a list needs 2, 3 or 7 numbers, got {p}")
    return sapien.Pose(p=p[:3], q=p[3:] if len(p) == 7 else list(spec.upright_q))


def finish_actor(builder, name: str, spec: AssetSpec, body_type: str, initial_pose) -> BuiltAsset:
    """Set the initial pose on an actor builder, build it with the body type, wrap it.

    Args:
        builder: A ManiSkill ``ActorBuilder`` with its shapes added.
        name: Unique actor name in the scene.
        spec: The asset's spec (used for the default pose).
        body_type: "dynamic", "kinematic" or "static".
        initial_pose: Anything ``as_pose`` accepts.

    Returns:
        The ``BuiltAsset``.
    """
    if body_type not in BODY_TYPES:
        raise ValueError(f"body_type must be one of {BODY_TYPES}, got {body_type!r}")
    builder.initial_pose = as_pose(initial_pose, spec)
    builder.set_physx_body_type(body_type)
    return BuiltAsset(entity=builder.build(name=name), spec=spec)
