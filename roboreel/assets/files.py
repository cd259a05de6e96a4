"""Loaders for real asset files: a mesh (visual + convex collision) or a URDF articulation.

These are how a task uses the paper's own assets (SAM3D meshes with V-HACD collisions,
PartNet-Mobility URDFs) instead of the procedural ones, by config alone::

    bowl:
      _target_: roboreel.assets.files.mesh_actor
      visual_path: /data/roboreel_assets/bowl/textured.glb
      collision_path: /data/roboreel_assets/bowl/vhacd.obj   # one object per convex piece
      upright_q: [0.7071068, 0.7071068, 0.0, 0.0]

The ``AssetSpec`` is computed from the collision mesh with trimesh, in the upright pose.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import sapien
import trimesh
from mani_skill.utils.geometry.trimesh_utils import get_component_meshes, merge_meshes
from mani_skill.utils.structs.pose import Pose

from roboreel.assets.cache import cached_file, convex_set_file
from roboreel.assets.colors import rgba
from roboreel.assets.spec import AssetSpec, BuiltAsset, as_pose, finish_actor

DECOMPOSITIONS = ("none", "coacd", "hull")


def _scale3(scale) -> list[float]:
    if isinstance(scale, int | float):
        return [float(scale)] * 3
    return [float(s) for s in scale]


def mesh_spec(
    name: str, path: str, *, scale=1.0, upright_q=(1.0, 0.0, 0.0, 0.0), extra=None
) -> AssetSpec:
    """Spawn geometry of a mesh file: bounds after scaling and turning upright.

    The actor's origin is the file's origin, so ``rest_z`` is minus the lowest upright z,
    and ``extra["bbox_center"]`` is where the bounding-box centre lies from the origin.

    Args:
        name: Asset name.
        path: Any mesh format trimesh reads.
        scale: Uniform or per-axis scale.
        upright_q: wxyz rotation that stands it upright.
        extra: More keys for ``spec.extra``.

    Returns:
        The ``AssetSpec``.
    """
    mesh = trimesh.load(path, force="mesh")
    rot = sapien.Pose(q=[float(v) for v in upright_q]).to_transformation_matrix()[:3, :3]
    verts = (np.asarray(mesh.vertices) * _scale3(scale)) @ rot.T
    lo, hi = verts.min(axis=0), verts.max(axis=0)
    return AssetSpec(
        name=name,
        half_size=tuple((hi - lo) / 2),
        footprint_radius=float(np.max(np.linalg.norm(verts[:, :2], axis=1))),
        upright_q=tuple(upright_q),
        rest_z=float(-lo[2]),
        extra={"bbox_center": tuple((hi + lo) / 2), "source": str(path), **(extra or {})},
    )


def coacd_pieces_file(path: str, **coacd_params) -> str:
    """Decompose a mesh with CoACD once and cache the pieces (one object per piece) as an OBJ.

    Args:
        path: The (concave) collision mesh.
        **coacd_params: Passed to ``coacd.run_coacd`` (threshold, max_convex_hull,
            resolution, mcts_iterations, ...); ``seed`` defaults to 0 so pieces are reproducible.

    Returns:
        The cached file's path.

    Raises:
        ImportError: The optional ``coacd`` package is not installed.
    """
    import coacd  # optional: only real, concave meshes without their own decomposition need it

    params = {"threshold": 0.05, "seed": 0, **coacd_params}
    key = hashlib.sha1(Path(path).read_bytes() + repr(sorted(params.items())).encode()).hexdigest()[
        :16
    ]
    hit = cached_file(f"coacd-collision-{key}.obj")
    if hit:
        return hit
    mesh = trimesh.load(path, force="mesh")
    coacd.set_log_level("error")
    parts = coacd.run_coacd(coacd.Mesh(mesh.vertices, mesh.faces), **params)
    return convex_set_file("coacd", [np.asarray(v) for v, _ in parts], key=key)


def mesh_actor(
    scene,
    name: str,
    *,
    visual_path: str,
    collision_path: str | None = None,
    scale=1.0,
    density: float = 1000.0,
    upright_q: Sequence[float] = (1.0, 0.0, 0.0, 0.0),
    body_type: str = "dynamic",
    initial_pose=None,
    color=None,
    decomposition: str = "none",
    decomposition_params: dict | None = None,
    extra: dict | None = None,
) -> BuiltAsset:
    """A rigid actor from mesh files: any visual mesh, and a convex decomposition for collision.

    Args:
        scene: The ``ManiSkillScene``.
        name: Unique actor name.
        visual_path: Visual mesh (glb / obj / ply / ...; textures are kept).
        collision_path: Collision mesh; defaults to the visual mesh.
        scale: Uniform or per-axis scale of both meshes.
        density: kg/m^3.
        upright_q: wxyz rotation that stands the object upright (the default orientation).
        body_type: "dynamic", "kinematic" or "static".
        initial_pose: Initial pose (``spec.as_pose``); None or [x, y] rests it upright.
        color: Palette name or RGBA that replaces the file's material; None keeps it.
        decomposition: How the collision mesh becomes convex shapes: "none" (each object in
            the file is one convex piece, e.g. a V-HACD export), "hull" (one convex hull of
            it all) or "coacd" (decompose it with CoACD, cached).
        decomposition_params: CoACD parameters (see ``coacd_pieces_file``).
        extra: More keys for ``spec.extra``.

    Returns:
        The ``BuiltAsset``; spec from the collision mesh's bounds (``mesh_spec``).
    """
    if decomposition not in DECOMPOSITIONS:
        raise ValueError(f"decomposition must be one of {DECOMPOSITIONS}, got {decomposition!r}")
    collision_path = str(collision_path or visual_path)
    scale = _scale3(scale)
    spec = mesh_spec(name, collision_path, scale=scale, upright_q=upright_q, extra=extra)
    builder = scene.create_actor_builder()
    material = None if color is None else sapien.render.RenderMaterial(base_color=rgba(color))
    builder.add_visual_from_file(str(visual_path), scale=scale, material=material)
    if decomposition == "hull":
        builder.add_convex_collision_from_file(collision_path, scale=scale, density=density)
    else:
        if decomposition == "coacd":
            collision_path = coacd_pieces_file(collision_path, **dict(decomposition_params or {}))
        builder.add_multiple_convex_collisions_from_file(
            collision_path, scale=scale, density=density
        )
    return finish_actor(builder, name, spec, body_type, initial_pose)


def _root_frame_collision_mesh(art) -> trimesh.Trimesh:
    """The articulation's collision mesh in its root frame at q = 0.

    Link poses come from the joint frames alone, not from the simulation, so this also works
    before a GPU simulation is initialised (when link poses cannot be read yet).
    """
    poses: dict[int, sapien.Pose] = {}

    def pose_of(link) -> sapien.Pose:
        if link.index not in poses:
            parent, joint = link.parent, link.joint
            poses[link.index] = (
                sapien.Pose()
                if parent is None
                else pose_of(parent) * joint.pose_in_parent * joint.pose_in_child.inv()
            )
        return poses[link.index]

    meshes = []
    for link in art._objs[0].links:
        mesh = merge_meshes(get_component_meshes(link))
        if mesh is not None:
            meshes.append(mesh.apply_transform(pose_of(link).to_transformation_matrix()))
    return merge_meshes(meshes)


def urdf_articulation(
    scene,
    name: str,
    *,
    urdf_path: str,
    scale: float = 1.0,
    fix_root_link: bool = True,
    initial_pose=None,
    upright_q: Sequence[float] = (1.0, 0.0, 0.0, 0.0),
    multiple_collisions: bool = True,
    extra: dict | None = None,
) -> BuiltAsset:
    """An articulation from a URDF (e.g. a PartNet-Mobility model), with ManiSkill's URDF loader.

    Args:
        scene: The ``ManiSkillScene``.
        name: Unique articulation name.
        urdf_path: The URDF; its meshes resolve relative to it.
        scale: Uniform scale (PartNet models carry one in their metadata).
        fix_root_link: Fix the root to the world.
        initial_pose: Root pose (``spec.as_pose``); None or [x, y] rests it upright there,
            measured from the built model.
        upright_q: wxyz rotation that stands the model upright.
        multiple_collisions: Treat each object of a collision mesh file as one convex piece
            (PartNet-Mobility's convention), instead of one hull per file.
        extra: More keys for ``spec.extra``.

    Returns:
        The ``BuiltAsset`` (entity: Articulation); extra: joints (active joint names),
        joint_qlimits, joint_types, links, bbox_center, source.
    """
    loader = scene.create_urdf_loader()
    loader.name = name
    loader.fix_root_link = fix_root_link
    loader.scale = float(scale)
    loader.load_multiple_collisions_from_file = multiple_collisions
    builder = loader.parse(str(urdf_path))["articulation_builders"][0]
    # rest_z is only known once the model is built: build upright at the given spot, measure,
    # then lift the pose that ManiSkill's scene setup puts the articulation at
    resting = initial_pose is None or (
        isinstance(initial_pose, Sequence) and len(initial_pose) == 2
    )
    probe = AssetSpec(
        name=name, half_size=(0, 0, 0), footprint_radius=0.0, upright_q=tuple(upright_q)
    )
    builder.initial_pose = as_pose(initial_pose, probe)
    art = builder.build(name=name, fix_root_link=fix_root_link)
    spec = _urdf_spec(name, art, upright_q, urdf_path, extra)
    if resting:
        xy = [0.0, 0.0] if initial_pose is None else [float(v) for v in initial_pose]
        art.initial_pose = Pose.create(spec.resting_pose(*xy))  # what scene setup applies
    return BuiltAsset(entity=art, spec=spec)


def _urdf_spec(name, art, upright_q, urdf_path, extra) -> AssetSpec:
    """Spec of a built articulation: bounds of its collision mesh at q = 0, turned upright."""
    mesh = _root_frame_collision_mesh(art)
    rot = sapien.Pose(q=[float(v) for v in upright_q]).to_transformation_matrix()[:3, :3]
    verts = np.asarray(mesh.vertices) @ rot.T
    lo, hi = verts.min(axis=0), verts.max(axis=0)
    joints = [j.name for j in art.active_joints]
    limits = art.qlimits[0].cpu().numpy()
    return AssetSpec(
        name=name,
        half_size=tuple((hi - lo) / 2),
        footprint_radius=float(np.max(np.linalg.norm(verts[:, :2], axis=1))),
        upright_q=tuple(upright_q),
        rest_z=float(-lo[2]),
        extra={
            "joints": tuple(joints),
            "joint_qlimits": {j: tuple(map(float, limits[i])) for i, j in enumerate(joints)},
            "joint_types": {j.name: j.type[0] for j in art.active_joints},
            "links": tuple(link.name for link in art.links),
            "bbox_center": tuple((hi + lo) / 2),
            "source": str(urdf_path),
            **(extra or {}),
        },
    )
