"""The paper's five distractor objects (banana, flipped bowl, mouse box, orange, soda can).

Distractors are kinematic by default: they never move, so they cannot disturb a recorded
start state, and a bank entry's ``distractor_names`` rebuild exactly the same scene.
"""

from __future__ import annotations

import numpy as np

from roboreel.assets.compound import Part, at, build_compound
from roboreel.assets.meshes import bowl_parts
from roboreel.assets.spec import BuiltAsset
from roboreel.assets.toys import ALONG_Z

DISTRACTOR_POOL = ("banana", "bowl", "mouse_box", "orange", "soda_can")


def build_banana(
    scene,
    name: str,
    *,
    color="yellow",
    body_type: str = "kinematic",
    initial_pose=None,
    length: float = 0.18,
    radius: float = 0.017,
) -> BuiltAsset:
    """A banana lying on its side: a chain of capsules along a circular arc, brown tips.

    Args:
        scene: The ``ManiSkillScene``.
        name: Unique actor name.
        color: Palette name or RGBA of the peel.
        body_type: "kinematic" (default), "dynamic" or "static".
        initial_pose: Initial pose (``spec.as_pose``); None or [x, y] rests it upright.
        length: Arc length.
        radius: Thickness radius.

    Returns:
        The ``BuiltAsset``.
    """
    n, bend = 5, 1.0  # five segments over a 1 rad arc
    arc_r = length / bend
    angles = np.linspace(-bend / 2, bend / 2, n + 1)
    pts = np.c_[arc_r * np.sin(angles), arc_r * np.cos(angles) - arc_r, np.full(n + 1, radius)]
    parts = []
    for k in range(n):
        a, b = pts[k], pts[k + 1]
        yaw = np.arctan2(*(b - a)[[1, 0]])
        q = (np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))
        r = radius * (0.75 if k in (0, n - 1) else 1.0)
        parts.append(
            Part(
                "capsule",
                at(*((a + b) / 2 - [0, 0, radius - r]), q=q),
                size=(r, np.linalg.norm(b - a) / 2),
                color=color,
            )
        )
    for end in (pts[0], pts[-1]):
        parts.append(
            Part(
                "sphere",
                at(*(end - [0, 0, radius * 0.25])),
                size=(radius * 0.5,),
                color="banana_brown",
                collision=False,
            )
        )
    return build_compound(
        scene, name, "banana", parts, body_type=body_type, initial_pose=initial_pose, density=900.0
    )


def _flip_upside_down(part: Part, height: float) -> Part:
    """The part turned 180 degrees about x and lifted by ``height`` (so the bottom stays at z = 0)."""
    flip = np.diag([1.0, -1.0, -1.0])
    lift = np.array([0.0, 0.0, height])
    if part.shape == "mesh":
        mesh = part.mesh.copy()
        mesh.vertices = mesh.vertices @ flip.T + lift
        return Part("mesh", mesh=mesh, color=part.color)
    return Part("convex_set", pieces=[p @ flip.T + lift for p in part.pieces])


def build_flipped_bowl(
    scene,
    name: str,
    *,
    color="cream",
    body_type: str = "kinematic",
    initial_pose=None,
    radius: float = 0.07,
    height: float = 0.05,
) -> BuiltAsset:
    """A bowl turned upside down; cream, so it is not mistaken for the task's grey bowl.

    Args:
        scene: The ``ManiSkillScene``.
        name: Unique actor name.
        color: Palette name or RGBA.
        body_type: "kinematic" (default), "dynamic" or "static".
        initial_pose: Initial pose (``spec.as_pose``); None or [x, y] rests it (identity = upside down).
        radius: Rim radius.
        height: Height.

    Returns:
        The ``BuiltAsset``.
    """
    parts, _ = bowl_parts(radius=radius, height=height, foot_radius=0.55 * radius, color=color)
    parts = [_flip_upside_down(p, height) for p in parts]
    return build_compound(
        scene,
        name,
        "flipped_bowl",
        parts,
        body_type=body_type,
        initial_pose=initial_pose,
        density=1500.0,
    )


def build_mouse_box(
    scene,
    name: str,
    *,
    color="navy",
    label_color="white",
    body_type: str = "kinematic",
    initial_pose=None,
    size=(0.12, 0.09, 0.05),
) -> BuiltAsset:
    """The retail box of a computer mouse, lying flat, with a pale label on top.

    Args:
        scene: The ``ManiSkillScene``.
        name: Unique actor name.
        color: Palette name or RGBA of the box.
        label_color: Palette name or RGBA of the label.
        body_type: "kinematic" (default), "dynamic" or "static".
        initial_pose: Initial pose (``spec.as_pose``); None or [x, y] rests it upright.
        size: Full size (x, y, z).

    Returns:
        The ``BuiltAsset``.
    """
    hx, hy, hz = (float(v) / 2 for v in size)
    parts = [
        Part("box", at(z=hz), size=(hx, hy, hz), color=color),
        Part(
            "box",
            at(-0.2 * hx, 0, 2 * hz + 5e-4),
            size=(0.55 * hx, 0.7 * hy, 5e-4),
            color=label_color,
            collision=False,
        ),
        Part(
            "box",
            at(0.6 * hx, 0, 2 * hz + 5e-4),
            size=(0.2 * hx, 0.2 * hy, 5e-4),
            color="light_blue",
            collision=False,
        ),
    ]
    return build_compound(
        scene,
        name,
        "mouse_box",
        parts,
        body_type=body_type,
        initial_pose=initial_pose,
        density=300.0,
    )


def build_orange(
    scene,
    name: str,
    *,
    color="orange",
    body_type: str = "kinematic",
    initial_pose=None,
    radius: float = 0.037,
) -> BuiltAsset:
    """An orange: a sphere on a small flattened base (so a dynamic one would not roll), with a stem.

    Args:
        scene: The ``ManiSkillScene``.
        name: Unique actor name.
        color: Palette name or RGBA.
        body_type: "kinematic" (default), "dynamic" or "static".
        initial_pose: Initial pose (``spec.as_pose``); None or [x, y] rests it upright.
        radius: Radius.

    Returns:
        The ``BuiltAsset``.
    """
    r = float(radius)
    parts = [
        Part("sphere", at(z=r), size=(r,), color=color),
        Part("cylinder", at(z=0.003, q=ALONG_Z), size=(0.3 * r, 0.003), visual=False),
        Part(
            "cylinder",
            at(z=2 * r + 0.002, q=ALONG_Z),
            size=(0.004, 0.004),
            color="leaf_green",
            collision=False,
        ),
    ]
    return build_compound(
        scene, name, "orange", parts, body_type=body_type, initial_pose=initial_pose, density=900.0
    )


def build_soda_can(
    scene,
    name: str,
    *,
    color="coke_red",
    body_type: str = "kinematic",
    initial_pose=None,
    radius: float = 0.033,
    height: float = 0.122,
) -> BuiltAsset:
    """A standing soda can (the paper's can of coke): red body, silver top and bottom.

    Args:
        scene: The ``ManiSkillScene``.
        name: Unique actor name.
        color: Palette name or RGBA of the body.
        body_type: "kinematic" (default), "dynamic" or "static".
        initial_pose: Initial pose (``spec.as_pose``); None or [x, y] rests it upright.
        radius: Radius.
        height: Height.

    Returns:
        The ``BuiltAsset``.
    """
    r, h, cap = float(radius), float(height), 0.006
    parts = [
        Part("cylinder", at(z=h / 2, q=ALONG_Z), size=(r, h / 2 - cap), color=color),
        Part("cylinder", at(z=cap / 2, q=ALONG_Z), size=(0.9 * r, cap / 2), color="silver"),
        Part("cylinder", at(z=h - cap / 2, q=ALONG_Z), size=(0.85 * r, cap / 2), color="silver"),
        Part(
            "box",
            at(-0.35 * r, 0.0, h / 2),
            size=(0.7 * r, 0.8 * r, 0.12 * h),
            color="white",
            collision=False,
        ),
    ]
    return build_compound(
        scene,
        name,
        "soda_can",
        parts,
        body_type=body_type,
        initial_pose=initial_pose,
        density=300.0,
    )


DISTRACTOR_BUILDERS = {
    "banana": build_banana,
    "bowl": build_flipped_bowl,
    "mouse_box": build_mouse_box,
    "orange": build_orange,
    "soda_can": build_soda_can,
}


def build_distractor(scene, kind: str, name: str, **kwargs) -> BuiltAsset:
    """Build one distractor of the pool by kind (kinematic unless ``body_type`` says otherwise).

    Args:
        scene: The ``ManiSkillScene``.
        kind: One of ``DISTRACTOR_POOL``.
        name: Unique actor name.
        **kwargs: Passed to the kind's builder (initial_pose, color, sizes, body_type).

    Returns:
        The ``BuiltAsset``.

    Raises:
        KeyError: ``kind`` is not in the pool (the message lists the pool).
    """
    if kind not in DISTRACTOR_BUILDERS:
        raise KeyError(f"unknown distractor {kind!r}; known: {', '.join(DISTRACTOR_POOL)}")
    return DISTRACTOR_BUILDERS[kind](scene, name, **kwargs)
