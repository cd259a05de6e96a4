"""The two soft toys (panda, elephant) as compounds of primitive shapes.

Both face local -x (their face points at a robot standing at -x when built with the
identity orientation), stand on flat-bottomed parts so they rest upright, and are about
6-9 cm in size so a Panda gripper (8 cm opening) closes on them across y.
"""

from __future__ import annotations

import numpy as np

from roboreel.assets.compound import Part, at, build_compound
from roboreel.assets.spec import BuiltAsset

# SAPIEN capsules / cylinders run along local x; these turn that axis to z or y.
ALONG_Z = (np.cos(np.pi / 4), 0.0, -np.sin(np.pi / 4), 0.0)
ALONG_Y = (np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4))


# Parts in metres at scale 1, base frame (z = 0 at the bottom, face towards -x):
# (shape, centre, axis, size, colour role, collides, drawn, mirrored in y)
PANDA_PARTS = (
    ("sphere", (0.006, 0, 0.024), None, (0.024,), "fur", True, True, False),  # belly
    ("cylinder", (0.006, 0, 0.003), "z", (0.015, 0.003), "fur", True, False, False),  # flat seat
    ("capsule", (-0.016, 0.013, 0.009), None, (0.009, 0.008), "patch", True, True, True),  # legs
    ("sphere", (-0.01, 0.02, 0.032), None, (0.009,), "patch", True, True, True),  # arms
    ("sphere", (0.003, 0, 0.059), None, (0.019,), "fur", True, True, False),  # head
    ("sphere", (0.006, 0.013, 0.074), None, (0.0065,), "patch", True, True, True),  # ears
    (
        "sphere",
        (-0.0125, 0.0075, 0.062),
        None,
        (0.0055,),
        "patch",
        False,
        True,
        True,
    ),  # eye patches
    ("sphere", (-0.0185, 0, 0.055), None, (0.003,), "patch", False, True, False),  # nose
)
ELEPHANT_PARTS = (
    ("box", (0.015, 0.011, 0.0125), None, (0.0065, 0.0065, 0.0125), "skin", True, False, True),
    ("box", (-0.015, 0.011, 0.0125), None, (0.0065, 0.0065, 0.0125), "skin", True, False, True),
    ("cylinder", (0.015, 0.011, 0.0125), "z", (0.0075, 0.0125), "skin", False, True, True),  # legs
    ("cylinder", (-0.015, 0.011, 0.0125), "z", (0.0075, 0.0125), "skin", False, True, True),
    ("capsule", (0, 0, 0.04), None, (0.019, 0.01), "skin", True, True, False),  # body
    ("sphere", (-0.03, 0, 0.052), None, (0.016,), "skin", True, True, False),  # head
    ("capsule", (-0.043, 0, 0.036), "z", (0.005, 0.012), "skin", True, True, False),  # trunk
    ("cylinder", (-0.025, 0.016, 0.054), "y", (0.014, 0.0015), "ear", True, True, True),  # ears
    ("sphere", (-0.0435, 0.0075, 0.057), None, (0.0025,), "eye", False, True, True),  # eyes
    ("capsule", (0.032, 0, 0.036), "z", (0.002, 0.007), "ear", False, True, False),  # tail
)
AXES = {None: (1.0, 0.0, 0.0, 0.0), "z": ALONG_Z, "y": ALONG_Y}


def toy_parts(table, scale: float, colors: dict) -> list[Part]:
    """Expand a part table (mirroring in y where marked) into scaled ``Part``s."""
    parts = []
    for shape, (x, y, z), axis, size, role, collides, drawn, mirrored in table:
        for sy in (-1, 1) if mirrored else (1,):
            parts.append(
                Part(
                    shape,
                    at(x * scale, sy * y * scale, z * scale, AXES[axis]),
                    size=tuple(v * scale for v in size),
                    color=colors[role],
                    collision=collides,
                    visual=drawn,
                )
            )
    return parts


def build_panda_toy(
    scene,
    name: str,
    *,
    color="white",
    patch_color="black",
    body_type: str = "dynamic",
    initial_pose=None,
    scale: float = 1.0,
    density: float = 300.0,
) -> BuiltAsset:
    """The black-and-white panda soft toy, sitting (about 6 x 6 x 8 cm).

    Args:
        scene: The ``ManiSkillScene``.
        name: Unique actor name.
        color: Palette name or RGBA of the white fur.
        patch_color: Palette name or RGBA of the ears, eye patches, arms and legs.
        body_type: "dynamic", "kinematic" or "static".
        initial_pose: Initial pose (``spec.as_pose``); None or [x, y] rests it upright.
        scale: Uniform size factor.
        density: kg/m^3 (stuffed plush).

    Returns:
        The ``BuiltAsset``; extra: grasp_width (its y extent).
    """
    parts = toy_parts(PANDA_PARTS, float(scale), {"fur": color, "patch": patch_color})
    return build_compound(
        scene,
        name,
        "panda_toy",
        parts,
        body_type=body_type,
        initial_pose=initial_pose,
        density=density,
        extra={"grasp_width": 0.058 * scale, "faces": "-x"},
    )


def build_elephant_toy(
    scene,
    name: str,
    *,
    color="elephant_grey",
    ear_color=(0.45, 0.47, 0.52, 1.0),
    body_type: str = "dynamic",
    initial_pose=None,
    scale: float = 1.0,
    density: float = 300.0,
) -> BuiltAsset:
    """The grey elephant soft toy, standing on four legs (about 8 x 4 x 7 cm).

    Args:
        scene: The ``ManiSkillScene``.
        name: Unique actor name.
        color: Palette name or RGBA of the body.
        ear_color: Palette name or RGBA of the ears and tail.
        body_type: "dynamic", "kinematic" or "static".
        initial_pose: Initial pose (``spec.as_pose``); None or [x, y] rests it upright.
        scale: Uniform size factor.
        density: kg/m^3 (stuffed plush).

    Returns:
        The ``BuiltAsset``; extra: grasp_width (its body's y extent).
    """
    colors = {"skin": color, "ear": ear_color, "eye": "black"}
    parts = toy_parts(ELEPHANT_PARTS, float(scale), colors)
    return build_compound(
        scene,
        name,
        "elephant_toy",
        parts,
        body_type=body_type,
        initial_pose=initial_pose,
        density=density,
        extra={"grasp_width": 0.038 * scale, "faces": "-x"},
    )
