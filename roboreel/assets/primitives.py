"""Primitive objects: the blue cube of pick_cube and push_cube."""

from __future__ import annotations

from roboreel.assets.compound import Part, at, build_compound
from roboreel.assets.spec import BuiltAsset


def build_cube(
    scene,
    name: str,
    *,
    color="blue",
    body_type: str = "dynamic",
    initial_pose=None,
    half_size: float = 0.02,
    density: float = 600.0,
) -> BuiltAsset:
    """A cube (the paper's blue cube, 4 cm across by default).

    Args:
        scene: The ``ManiSkillScene``.
        name: Unique actor name.
        color: Palette name or RGBA.
        body_type: "dynamic", "kinematic" or "static".
        initial_pose: Initial pose (``spec.as_pose``); None or [x, y] rests it upright.
        half_size: Half edge length, metres.
        density: kg/m^3 (a wooden block by default).

    Returns:
        The ``BuiltAsset``; ``spec.extra["half_size"]`` is the half edge length.
    """
    h = float(half_size)
    part = Part("box", at(z=h), size=(h, h, h), color=color)
    return build_compound(
        scene,
        name,
        "cube",
        [part],
        body_type=body_type,
        initial_pose=initial_pose,
        density=density,
        extra={"half_size": h},
    )
