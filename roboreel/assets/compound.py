"""Rigid objects as a list of parts: primitives, smooth visual meshes and convex-piece sets.

Every procedural rigid builder describes its object in a "base frame" (z = 0 at the bottom,
upright) as ``Part``s; ``build_compound`` computes the bounding box, moves the actor origin
to the box centre (the package convention), derives the ``AssetSpec`` and builds the actor.
Capsules and cylinders follow SAPIEN: their axis is the part's local x axis.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import sapien
import trimesh

from roboreel.assets.cache import convex_set_file, visual_mesh_file
from roboreel.assets.colors import rgba
from roboreel.assets.spec import AssetSpec, BuiltAsset, finish_actor

SHAPES = ("box", "sphere", "capsule", "cylinder", "mesh", "convex_set")


@dataclass
class Part:
    """One piece of a compound object, in the object's base frame.

    Attributes:
        shape: One of ``SHAPES``. "mesh" is visual only, "convex_set" collision only.
        pose: Pose of the part in the base frame.
        size: box: half sizes (3); sphere: (radius,); capsule / cylinder: (radius, half_length).
        color: Palette name or RGBA (visual parts).
        mesh: The trimesh of a "mesh" part.
        pieces: Vertex arrays of a "convex_set" part, one convex hull each.
        visual: Whether the part is drawn.
        collision: Whether the part collides.
        density: kg/m^3 of the part's collision; None uses the object's density.
    """

    shape: str
    pose: sapien.Pose = field(default_factory=sapien.Pose)
    size: tuple = ()
    color: object = "grey"
    mesh: trimesh.Trimesh | None = None
    pieces: Sequence[np.ndarray] = ()
    visual: bool = True
    collision: bool = True
    density: float | None = None

    def __post_init__(self):
        if self.shape not in SHAPES:
            raise ValueError(f"unknown part shape {self.shape!r}; known: {SHAPES}")
        if self.shape == "mesh":
            self.collision = False
        if self.shape == "convex_set":
            self.visual = False


def at(x: float = 0.0, y: float = 0.0, z: float = 0.0, q=(1.0, 0.0, 0.0, 0.0)) -> sapien.Pose:
    """Shorthand for ``sapien.Pose(p=[x, y, z], q=q)``."""
    return sapien.Pose(p=[x, y, z], q=list(q))


def part_points(part: Part) -> np.ndarray:
    """Points of the part (base frame) whose bounding box equals the part's bounding box."""
    mat = part.pose.to_transformation_matrix()
    rot, c = mat[:3, :3], mat[:3, 3]
    if part.shape == "box":
        corners = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).T.reshape(-1, 3)
        return c + (corners * np.asarray(part.size)) @ rot.T
    if part.shape == "sphere":
        return c + part.size[0] * np.vstack([np.eye(3), -np.eye(3)])
    if part.shape in ("capsule", "cylinder"):
        r, hl = part.size
        ends = c + np.outer([-hl, hl], rot[:, 0])
        if part.shape == "capsule":
            ext = np.full(3, r)
        else:  # a disc of radius r reaches r * sqrt(1 - a_i^2) along world axis i
            ext = r * np.sqrt(np.clip(1.0 - rot[:, 0] ** 2, 0.0, 1.0))
        return np.vstack([ends + ext, ends - ext, ends + ext * [1, -1, 1], ends - ext * [1, -1, 1]])
    verts = part.mesh.vertices if part.shape == "mesh" else np.vstack(part.pieces)
    return np.asarray(verts) @ rot.T + c


def _xy_radius(part: Part, offset: np.ndarray) -> float:
    """Radius of the xy circle around ``offset`` that covers the part."""
    pts = part_points(part)[:, :2] - offset[:2]
    if part.shape in ("sphere", "capsule", "cylinder"):
        # the sampled points miss the round silhouette: add the radius to the axis points
        mat = part.pose.to_transformation_matrix()
        hl = part.size[1] if len(part.size) > 1 else 0.0
        ends = mat[:3, 3] + np.outer([-hl, hl], mat[:3, 0])
        return float(np.max(np.linalg.norm(ends[:, :2] - offset[:2], axis=1)) + part.size[0])
    return float(np.max(np.linalg.norm(pts, axis=1)))


def _material(color) -> sapien.render.RenderMaterial:
    return sapien.render.RenderMaterial(base_color=rgba(color), roughness=0.6)


def _add_part(builder, part: Part, kind: str, density: float) -> None:
    pose, d = part.pose, part.density or density
    if part.shape == "mesh":
        builder.add_visual_from_file(
            visual_mesh_file(kind, part.mesh), pose=pose, material=_material(part.color)
        )
        return
    if part.shape == "convex_set":
        builder.add_multiple_convex_collisions_from_file(
            convex_set_file(kind, part.pieces), pose=pose, density=d
        )
        return
    if part.shape == "box":
        kw = dict(half_size=list(part.size))
    elif part.shape == "sphere":
        kw = dict(radius=part.size[0])
    else:
        kw = dict(radius=part.size[0], half_length=part.size[1])
    if part.collision:
        getattr(builder, f"add_{part.shape}_collision")(pose=pose, density=d, **kw)
    if part.visual:
        getattr(builder, f"add_{part.shape}_visual")(
            pose=pose, material=_material(part.color), **kw
        )


def build_compound(
    scene,
    name: str,
    kind: str,
    parts: Sequence[Part],
    *,
    body_type: str = "dynamic",
    initial_pose=None,
    density: float = 1000.0,
    extra: dict | None = None,
) -> BuiltAsset:
    """Build a rigid actor from parts, with its origin at the centre of its bounding box.

    Args:
        scene: The ``ManiSkillScene``.
        name: Unique actor name.
        kind: Asset kind, stored as ``spec.name`` and used to name cached files.
        parts: The parts, in the base frame (upright, z = 0 at the bottom).
        body_type: "dynamic", "kinematic" or "static".
        initial_pose: Initial pose (``spec.as_pose``); None or [x, y] rests it upright.
        density: Default density (kg/m^3) of collision parts.
        extra: Task-specific geometry for ``spec.extra``; heights in it are measured from
            the object's bottom (the table when resting).

    Returns:
        The ``BuiltAsset``.
    """
    pts = np.vstack([part_points(p) for p in parts])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre = (lo + hi) / 2.0
    coll_lo = min(part_points(p)[:, 2].min() for p in parts if p.collision)
    spec = AssetSpec(
        name=kind,
        half_size=tuple((hi - lo) / 2.0),
        footprint_radius=max(_xy_radius(p, centre) for p in parts),
        rest_z=float(centre[2] - coll_lo),
        extra=dict(extra or {}),
    )
    builder = scene.create_actor_builder()
    shift = sapien.Pose(p=list(-centre))
    for p in parts:
        shifted = Part(**{**p.__dict__, "pose": shift * p.pose})
        _add_part(builder, shifted, kind, density)
    return finish_actor(builder, name, spec, body_type, initial_pose)
