"""Articulated assets: the white drawer cabinet and the toaster, built with SAPIEN's articulation builder.

Frames: the root link's origin is the centre of the body box (handles / lever excluded),
so resting on the table the root sits at z = ``spec.rest_z``; the front (handles, lever)
faces local -x. Every position in ``spec.extra`` is in the root frame unless it says
"link frame".

SAPIEN's articulation builder drops joint friction (and damping when given with a
limit-only drive), so both are set on the built joints.
"""

from __future__ import annotations

import numpy as np
import sapien

from roboreel.assets.colors import rgba
from roboreel.assets.spec import AssetSpec, BuiltAsset, as_pose

# A prismatic joint moves its child along the joint frame's x axis; these frames turn
# that axis so positive q opens a drawer towards -x and pushes the lever down (-z).
TOWARDS_MINUS_X = (0.0, 0.0, 0.0, 1.0)
TOWARDS_MINUS_Z = (np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0)
DRAWER_WALL, DRAWER_FRONT = 0.008, 0.012  # drawer board thicknesses, metres


def _box(link, centre, half, color, collision: bool = True, density: float = 600.0) -> None:
    """Add a coloured box (collision and visual) to a link builder; 600 kg/m^3 is painted board."""
    pose = sapien.Pose(p=[float(v) for v in centre])
    half = [float(v) for v in half]
    if collision:
        link.add_box_collision(pose=pose, half_size=half, density=density)
    link.add_box_visual(
        pose=pose,
        half_size=half,
        material=sapien.render.RenderMaterial(base_color=rgba(color), roughness=0.7),
    )


def _carcass(root, D, W, H, t, bays, color) -> None:
    """Bottom, top, sides, back and the dividers between the drawer bays."""
    _box(root, (0, 0, -H / 2 + t / 2), (D / 2, W / 2, t / 2), color)
    _box(root, (0, 0, H / 2 - t / 2), (D / 2, W / 2, t / 2), color)
    for s in (-1, 1):
        _box(root, (0, s * (W / 2 - t / 2), 0), (D / 2, t / 2, H / 2), color)
    _box(root, (D / 2 - t / 2, 0, 0), (t / 2, W / 2, H / 2), color)
    for z_lo, _ in bays[1:]:
        _box(root, (0, 0, z_lo - t / 2), (D / 2, W / 2 - t, t / 2), color)


def _drawer(link, half, wall, front, handle, color, handle_color) -> dict:
    """A drawer box open at the top, with its front panel and a bar handle; link frame at its centre.

    Returns the drawer's inner box and handle centre, both in the link frame.
    """
    dx, dy, dz = half
    length, thick, reach = handle
    _box(link, (-dx + front / 2, 0, 0), (front / 2, dy, dz), color)
    _box(link, (0, 0, -dz + wall / 2), (dx, dy, wall / 2), color)
    for s in (-1, 1):
        _box(link, (0, s * (dy - wall / 2), 0), (dx, wall / 2, dz), color)
    _box(link, (dx - wall / 2, 0, 0), (wall / 2, dy, dz), color)
    bar = (-dx - reach + thick / 2, 0.0, 0.0)
    _box(link, bar, (thick / 2, length / 2, thick / 2), handle_color)
    for s in (-1, 1):
        post = (-dx - (reach - thick) / 2, s * (length / 2 - thick / 2), 0)
        _box(link, post, ((reach - thick) / 2, thick / 2, thick / 2), handle_color)
    lo = np.array([-dx + front, -dy + wall, -dz + wall])
    hi = np.array([dx - wall, dy - wall, dz])
    return {
        "inner_box": {"center": tuple((lo + hi) / 2), "half_size": tuple((hi - lo) / 2)},
        "handle_center": bar,
    }


def _drawer_layout(D, W, H, t, n, clearance):
    """Bays (bottom z, height) from the bottom up, and each drawer's closed centre and half size."""
    bay = (H - 2 * t - (n - 1) * t) / n
    bays = [(-H / 2 + t + k * (bay + t), bay) for k in range(n)]
    half = ((D - t - clearance) / 2, W / 2 - t - clearance, bay / 2 - clearance)
    centres = [((-t - clearance) / 2, 0.0, z_lo + bay / 2) for z_lo, _ in bays]
    return bays, half, centres


def _drawer_link(ab, root, k, centre, half, open_range, handle, color, handle_color) -> dict:
    """Add drawer k as a prismatic child of the carcass; return its joint name and geometry."""
    link = ab.create_link_builder(root)
    link.set_name(f"drawer_{k}")
    link.set_joint_name(f"drawer_{k}_slide")
    link.set_joint_properties(
        "prismatic",
        limits=[[0.0, open_range]],
        pose_in_parent=sapien.Pose(p=list(centre), q=list(TOWARDS_MINUS_X)),
        pose_in_child=sapien.Pose(q=list(TOWARDS_MINUS_X)),
    )
    geo = _drawer(link, half, DRAWER_WALL, DRAWER_FRONT, handle, color, handle_color)
    return {"joint": f"drawer_{k}_slide", "origin": tuple(centre), **geo}


def _cabinet_spec(drawers: dict, size, half, open_range, handle) -> AssetSpec:
    """The cabinet's spec: body box, footprint and everything a drawer task reads."""
    (D, W, H), (length, _, reach) = size, handle
    links = list(drawers)
    joints = [d["joint"] for d in drawers.values()]
    floors = {ln: d["origin"][2] - half[2] + DRAWER_WALL for ln, d in drawers.items()}
    front = D / 2 + reach
    return AssetSpec(
        name="drawer_cabinet",
        half_size=(D / 2, W / 2, H / 2),
        footprint_radius=float(max(np.hypot(D / 2, W / 2), np.hypot(front, length / 2))),
        extra=dict(
            drawer_joints=tuple(joints),
            drawer_links=tuple(links),
            task_drawer_joint=joints[0],
            task_drawer_link=links[0],
            drawer_qlimits={j: (0.0, open_range) for j in joints},
            open_direction=(-1.0, 0.0, 0.0),
            drawer_inner_boxes={ln: d["inner_box"] for ln, d in drawers.items()},
            handle_centers={ln: d["handle_center"] for ln, d in drawers.items()},
            drawer_origins={ln: d["origin"] for ln, d in drawers.items()},
            drawer_floor_z=floors,
            lowest_drawer_z=(floors[links[0]], floors[links[1]]),
            front_x=-D / 2,
            footprint_radius_open=float(np.hypot(front + open_range, W / 2)),
        ),
    )


def _set_joint_dynamics(joint, *, friction: float, stiffness: float, damping: float) -> None:
    """Friction and drive of a built joint (the builder's values never reach PhysX)."""
    joint.set_friction(friction)
    joint.set_drive_properties(stiffness=stiffness, damping=damping)
    for j in joint._objs:  # raw PhysX joints: also valid before the GPU sim is initialised
        j.set_drive_target(0.0)


def build_drawer_cabinet(
    scene,
    name: str,
    *,
    color="white",
    handle_color="light_grey",
    initial_pose=None,
    fix_root_link: bool = True,
    width: float = 0.32,
    depth: float = 0.30,
    height: float = 0.38,
    n_drawers: int = 3,
    panel: float = 0.012,
    open_range: float = 0.20,
    handle_length: float = 0.10,
    handle_thickness: float = 0.015,
    handle_reach: float = 0.03,
    joint_friction: float = 0.2,
    joint_damping: float = 5.0,
) -> BuiltAsset:
    """The white drawer cabinet: stacked prismatic drawers, each with a bar handle; drawer 0 is the bottom (task) one.

    Drawer k's joint is ``drawer_{k}_slide`` and its link ``drawer_{k}``; q = 0 is closed
    and positive q pulls the drawer out towards local -x (``extra["open_direction"]``).

    Args:
        scene: The ``ManiSkillScene``.
        name: Unique articulation name.
        color: Palette name or RGBA of the carcass and drawers.
        handle_color: Palette name or RGBA of the handles.
        initial_pose: Root pose (``spec.as_pose``); None or [x, y] rests it on the table there.
        fix_root_link: Fix the cabinet to the world (the tasks do).
        width: Outer size along y.
        depth: Outer size along x.
        height: Outer size along z.
        n_drawers: Number of drawers (>= 2).
        panel: Carcass panel thickness.
        open_range: Travel of each drawer (upper joint limit).
        handle_length: Length of a handle bar along y.
        handle_thickness: Square cross-section of the bar and its posts.
        handle_reach: How far the handle stands out of the drawer front.
        joint_friction: PhysX joint friction coefficient of each slide.
        joint_damping: Viscous damping of each slide, N s / m.

    Returns:
        The ``BuiltAsset`` (entity: Articulation). extra: drawer_joints, drawer_links (bottom
        first), task_drawer_joint, task_drawer_link, drawer_qlimits, open_direction,
        drawer_inner_boxes and handle_centers (link frame), drawer_origins (each link's
        origin at q = 0), drawer_floor_z (top of each drawer's floor),
        lowest_drawer_z, front_x, footprint_radius_open, joint_friction, joint_damping.
    """
    D, W, H, t = depth, width, height, panel
    bays, half, centres = _drawer_layout(D, W, H, t, n_drawers, clearance=0.003)
    ab = scene.create_articulation_builder()
    root = ab.create_link_builder()
    root.set_name("carcass")
    _carcass(root, D, W, H, t, bays, color)
    handle = (handle_length, handle_thickness, handle_reach)
    drawers = {
        f"drawer_{k}": _drawer_link(
            ab, root, k, centre, half, open_range, handle, color, handle_color
        )
        for k, centre in enumerate(centres)
    }
    spec = _cabinet_spec(drawers, (D, W, H), half, open_range, handle)
    spec.extra.update(joint_friction=joint_friction, joint_damping=joint_damping)
    ab.initial_pose = as_pose(initial_pose, spec)
    art = ab.build(name=name, fix_root_link=fix_root_link)
    for j in spec.extra["drawer_joints"]:
        _set_joint_dynamics(
            art.active_joints_map[j], friction=joint_friction, stiffness=0.0, damping=joint_damping
        )
    return BuiltAsset(entity=art, spec=spec)


def _toaster_body(root, L, W, H, lever, color, dark) -> None:
    """The toaster's shell, its two bread slots and the vertical slot the lever runs in (visual)."""
    _box(root, (0, 0, 0), (L / 2, W / 2, H / 2), color, density=400.0)
    for s in (-1, 1):
        _box(root, (0, s * W / 5, H / 2 + 5e-4), (0.38 * L, 0.012, 5e-4), dark, collision=False)
    top, bottom = lever["top"], lever["top"] - lever["travel"]
    _box(
        root,
        (-L / 2 - 5e-4, 0, (top + bottom) / 2),
        (5e-4, 0.005, (top - bottom) / 2 + 0.01),
        dark,
        collision=False,
    )


def _lever_link(ab, root, knob_c, knob_half, travel, color) -> None:
    """The lever: a knob on a vertical slide (q grows downwards), a thin stem into the slot."""
    link = ab.create_link_builder(root)
    link.set_name("lever")
    link.set_joint_name("lever_slide")
    link.set_joint_properties(
        "prismatic",
        limits=[[0.0, travel]],
        pose_in_parent=sapien.Pose(p=list(knob_c), q=list(TOWARDS_MINUS_Z)),
        pose_in_child=sapien.Pose(q=list(TOWARDS_MINUS_Z)),
    )
    _box(link, (0, 0, 0), knob_half, color, density=800.0)
    # the stem stays visual only, so the lever never rubs the shell it slides along
    _box(link, (knob_half[0] + 0.001, 0, 0), (0.0012, 0.004, 0.003), color, collision=False)


def build_toaster(
    scene,
    name: str,
    *,
    color="silver",
    lever_color="black",
    initial_pose=None,
    fix_root_link: bool = True,
    length: float = 0.26,
    width: float = 0.16,
    height: float = 0.18,
    lever_travel: float = 0.06,
    lever_top: float = 0.15,
    knob_size=(0.03, 0.04, 0.014),
    spring_stiffness: float = 150.0,
    spring_damping: float = 3.0,
) -> BuiltAsset:
    """A two-slot toaster whose lever slides down a vertical prismatic joint and springs back up.

    The lever (link ``lever``, joint ``lever_slide``) is on the -x face. q = 0 is up,
    q = ``lever_travel`` is fully pressed (q grows downwards). The lever link ignores
    gravity and a drive spring with target 0 returns it to the top when released.

    Args:
        scene: The ``ManiSkillScene``.
        name: Unique articulation name.
        color: Palette name or RGBA of the shell.
        lever_color: Palette name or RGBA of the lever knob and slots.
        initial_pose: Root pose (``spec.as_pose``); None or [x, y] rests it on the table there.
        fix_root_link: Fix the toaster to the world (pressing must not push it away).
        length: Shell size along x (the lever's face is at -x).
        width: Shell size along y.
        height: Shell size along z.
        lever_travel: Downward travel of the lever.
        lever_top: Height of the knob's centre above the table when up.
        knob_size: Knob's full size (out of the face, along y, along z).
        spring_stiffness: Return spring, N / m (full press needs stiffness * travel newtons).
        spring_damping: Spring damping, N s / m.

    Returns:
        The ``BuiltAsset`` (entity: Articulation). extra: lever_joint, lever_link,
        lever_qlimits, lever_travel, lever_down_sign, knob_center (root frame, lever up),
        knob_half_size, spring_stiffness.
    """
    L, W, H = length, width, height
    knob_half = tuple(float(v) / 2 for v in knob_size)
    lever = {"top": lever_top - H / 2, "travel": lever_travel}
    knob_c = (-L / 2 - 0.002 - knob_half[0], 0.0, lever["top"])
    ab = scene.create_articulation_builder()
    root = ab.create_link_builder()
    root.set_name("body")
    _toaster_body(root, L, W, H, lever, color, lever_color)
    _lever_link(ab, root, knob_c, knob_half, lever_travel, lever_color)
    spec = AssetSpec(
        name="toaster",
        half_size=(L / 2, W / 2, H / 2),
        footprint_radius=float(
            max(np.hypot(L / 2, W / 2), np.hypot(-knob_c[0] + knob_half[0], knob_half[1]))
        ),
        extra=dict(
            lever_joint="lever_slide",
            lever_link="lever",
            lever_qlimits=(0.0, lever_travel),
            lever_travel=lever_travel,
            lever_down_sign=1.0,
            knob_center=knob_c,
            knob_half_size=knob_half,
            spring_stiffness=spring_stiffness,
        ),
    )
    ab.initial_pose = as_pose(initial_pose, spec)
    art = ab.build(name=name, fix_root_link=fix_root_link)
    art.links_map["lever"].disable_gravity = True
    _set_joint_dynamics(
        art.active_joints_map["lever_slide"],
        friction=0.0,
        stiffness=spring_stiffness,
        damping=spring_damping,
    )
    return BuiltAsset(entity=art, spec=spec)
