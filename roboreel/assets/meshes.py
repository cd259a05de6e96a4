"""Revolved containers: bowl, plate, cup, pot, lid and basket.

Visual: a smooth trimesh surface of revolution. Collision: the concave body as a union of
convex pieces generated here (a bottom disc plus a ring of wall segments per height band),
which is exact up to the polygon's chords, deterministic and fast, unlike a decomposition
of the visual mesh. Both are written once to the cache (``roboreel.assets.cache``).

All sizes are metres; every height in ``spec.extra`` is measured from the object's bottom,
so with the object resting on the table it is a height above the table.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import trimesh

from roboreel.assets.compound import Part, at, build_compound
from roboreel.assets.spec import BuiltAsset

CUP_COLORS = ("red", "dark_blue", "light_blue")


def revolve(profile: Sequence[tuple[float, float]], sections: int = 64) -> trimesh.Trimesh:
    """Smooth-shaded surface of revolution about z of an (r, z) profile, counter-clockwise.

    A profile whose ends are not both on the axis (a ring) is closed here.
    """
    profile = [tuple(map(float, p)) for p in profile]
    if profile[0][0] != 0.0 or profile[-1][0] != 0.0:
        profile.append(profile[0])
    mesh = trimesh.creation.revolve(np.asarray(profile), sections=sections)
    if mesh.volume < 0:
        mesh.invert()
    return mesh.smooth_shaded


def frustum_piece(r0: float, r1: float, z0: float, z1: float, segments: int = 24) -> np.ndarray:
    """Vertices of a convex polygonal frustum (radius r0 at z0, r1 at z1); r0 == r1 is a disc."""
    th = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    ring = np.c_[np.cos(th), np.sin(th)]
    return np.vstack(
        [np.c_[r0 * ring, np.full(segments, z0)], np.c_[r1 * ring, np.full(segments, z1)]]
    )


def ring_pieces(
    z: Sequence[float], r_out: Sequence[float], r_in: Sequence[float], segments: int
) -> list[np.ndarray]:
    """Convex pieces of a revolved wall between an outer and an inner radius profile.

    Each height band ``z[k]..z[k+1]`` is cut into ``segments`` angular pieces, each the hull
    of its 8 corners. The outer corners sit on the circumscribed polygon so the collision
    never lies inside the visual surface (grasps close on the wall, not on air).
    """
    cover = 1.0 / np.cos(np.pi / segments)
    th = np.linspace(0.0, 2 * np.pi, segments + 1)
    pieces = []
    for k in range(len(z) - 1):
        for j in range(segments):
            pts = [
                (r * np.cos(t), r * np.sin(t), z[kk])
                for t in th[j : j + 2]
                for kk in (k, k + 1)
                for r in (r_out[kk] * cover, r_in[kk])
            ]
            pieces.append(np.asarray(pts))
    return pieces


def revolved_pieces(section: Sequence[tuple[float, float]], segments: int) -> list[np.ndarray]:
    """Convex pieces of a solid ring whose (r, z) cross-section is the convex polygon ``section``.

    Radii are scaled to the circumscribed polygon, like ``ring_pieces``' outer corners.
    """
    cover = 1.0 / np.cos(np.pi / segments)
    th = np.linspace(0.0, 2 * np.pi, segments + 1)
    sec = np.asarray(section, dtype=float)
    return [
        np.asarray(
            [
                (r * cover * np.cos(t), r * cover * np.sin(t), z)
                for t in th[j : j + 2]
                for r, z in sec
            ]
        )
        for j in range(segments)
    ]


def _profile(outer: Callable, inner: Callable, height: float, floor: float, n: int = 24) -> list:
    """Closed (r, z) profile of a container: bottom, outer wall up, rim, inner wall down, floor."""
    zo = np.linspace(0.0, height, n)
    zi = np.linspace(height, floor, n)
    return [(0.0, 0.0), *[(outer(z), z) for z in zo], *[(inner(z), z) for z in zi], (0.0, floor)]


def container_parts(
    outer, inner, *, height, floor, bottom_radius, bands=(0.0, 1.0), segments=16, color
) -> list[Part]:
    """Visual and collision parts of a revolved container from its wall radius functions r(z).

    Args:
        outer: Outer wall radius as a function of z (0 at the bottom, ``height`` at the rim).
        inner: Inner wall radius as a function of z (used for z >= ``floor``).
        height: Rim height.
        floor: Height of the inner floor.
        bottom_radius: Radius of the floor disc.
        bands: Height fractions where the collision wall is split (more for curved walls).
        segments: Angular wall pieces per band.
        color: Palette name or RGBA.

    Returns:
        ``[visual mesh part, convex-set collision part]``, in the base frame.
    """
    levels = np.asarray(bands) * height
    pieces = ring_pieces(
        levels, [outer(z) for z in levels], [inner(max(z, floor)) for z in levels], segments
    )
    pieces.append(frustum_piece(bottom_radius, bottom_radius, 0.0, floor))
    return [
        Part("mesh", mesh=revolve(_profile(outer, inner, height, floor)), color=color),
        Part("convex_set", pieces=pieces),
    ]


def _container(
    scene,
    name,
    kind,
    outer,
    inner,
    *,
    body_type,
    initial_pose,
    density,
    extra,
    more_parts=(),
    **shape,
) -> BuiltAsset:
    """Build a revolved container (see ``container_parts``) plus any extra parts."""
    parts = [*container_parts(outer, inner, **shape), *more_parts]
    return build_compound(
        scene,
        name,
        kind,
        parts,
        body_type=body_type,
        initial_pose=initial_pose,
        density=density,
        extra=extra,
    )


def _linear(r0: float, r1: float, z0: float, z1: float) -> Callable[[float], float]:
    """Radius that varies linearly from r0 at z0 to r1 at z1 (a straight, tapered wall)."""
    return lambda z: r0 + (r1 - r0) * (z - z0) / (z1 - z0)


def bowl_parts(
    *, radius=0.075, height=0.055, foot_radius=0.04, wall=0.005, floor=0.006, color="grey"
) -> tuple[list[Part], dict]:
    """Parts (base frame) and ``spec.extra`` of a bowl with a flat foot and a curved wall."""
    R, H, f, t = radius, height, foot_radius, wall

    def outer(z):
        return f + (R - f) * np.sqrt(max(0.0, 1.0 - (1.0 - z / H) ** 2))

    def inner(z):
        u = (z - floor) / (H - floor)
        return (f - t) + (R - f) * np.sqrt(max(0.0, 1.0 - (1.0 - u) ** 2))

    parts = container_parts(
        outer,
        inner,
        height=H,
        floor=floor,
        bottom_radius=f,
        bands=(0.0, 0.1, 0.3, 0.6, 1.0),
        segments=16,
        color=color,
    )
    return parts, dict(
        radius=R, inner_radius=R - t, rim_height=H, foot_radius=f, floor_height=floor
    )


def build_bowl(
    scene,
    name: str,
    *,
    color="grey",
    body_type: str = "dynamic",
    initial_pose=None,
    radius: float = 0.075,
    height: float = 0.055,
    foot_radius: float = 0.04,
    wall: float = 0.005,
    floor: float = 0.006,
    density: float = 1500.0,
) -> BuiltAsset:
    """A round bowl (the paper's grey bowl) with a flat foot and a curved wall.

    Args:
        scene: The ``ManiSkillScene``.
        name: Unique actor name.
        color: Palette name or RGBA.
        body_type: "dynamic", "kinematic" or "static".
        initial_pose: Initial pose (``spec.as_pose``); None or [x, y] rests it upright.
        radius: Outer radius at the rim.
        height: Total height.
        foot_radius: Radius of the flat foot it stands on.
        wall: Wall thickness.
        floor: Floor thickness.
        density: kg/m^3 (ceramic).

    Returns:
        The ``BuiltAsset``; extra: radius, inner_radius, rim_height, foot_radius, floor_height.
    """
    parts, extra = bowl_parts(
        radius=radius, height=height, foot_radius=foot_radius, wall=wall, floor=floor, color=color
    )
    return build_compound(
        scene,
        name,
        "bowl",
        parts,
        body_type=body_type,
        initial_pose=initial_pose,
        density=density,
        extra=extra,
    )


def build_plate(
    scene,
    name: str,
    *,
    color="grey",
    body_type: str = "dynamic",
    initial_pose=None,
    radius: float = 0.10,
    height: float = 0.02,
    well_radius: float = 0.065,
    foot_radius: float = 0.07,
    wall: float = 0.004,
    floor: float = 0.006,
    density: float = 2000.0,
) -> BuiltAsset:
    """A round plate (the paper's grey plate): a flat well and a sloped rim.

    Args:
        scene: The ``ManiSkillScene``.
        name: Unique actor name.
        color: Palette name or RGBA.
        body_type: "dynamic", "kinematic" or "static".
        initial_pose: Initial pose (``spec.as_pose``); None or [x, y] rests it upright.
        radius: Outer radius.
        height: Height of the rim top.
        well_radius: Radius of the flat centre (where a bowl sits).
        foot_radius: Radius of the flat underside (>= well_radius).
        wall: Rim thickness.
        floor: Thickness of the centre.
        density: kg/m^3 (ceramic).

    Returns:
        The ``BuiltAsset``; extra: radius, well_radius, rim_height, floor_height.
    """
    outer = _linear(max(foot_radius, well_radius), radius, 0.0, height)
    inner = _linear(well_radius, radius - wall, floor, height)
    # the collision rim is solid down to the table: a thin sloped slab of convex pieces makes
    # PhysX's PCM report deep false contacts with objects set on the plate
    section = [
        (well_radius, 0.0),
        (radius, 0.0),
        (radius, height),
        (radius - wall, height),
        (well_radius, floor),
    ]
    pieces = [frustum_piece(well_radius, well_radius, 0.0, floor), *revolved_pieces(section, 24)]
    parts = [
        Part("mesh", mesh=revolve(_profile(outer, inner, height, floor)), color=color),
        Part("convex_set", pieces=pieces),
    ]
    extra = dict(radius=radius, well_radius=well_radius, rim_height=height, floor_height=floor)
    return build_compound(
        scene,
        name,
        "plate",
        parts,
        body_type=body_type,
        initial_pose=initial_pose,
        density=density,
        extra=extra,
    )


def build_cup(
    scene,
    name: str,
    *,
    color="red",
    body_type: str = "dynamic",
    initial_pose=None,
    top_radius: float = 0.036,
    bottom_radius: float = 0.028,
    height: float = 0.08,
    wall: float = 0.004,
    floor: float = 0.006,
    density: float = 1000.0,
) -> BuiltAsset:
    """A tapered plastic cup; ``color`` is "red", "dark_blue" or "light_blue" in the paper.

    Identical tapered cups nest: the upper one's base ends up about ``nest_height`` above
    the lower one's base (the walls' polygonal collision adds a few millimetres).

    Args:
        scene: The ``ManiSkillScene``.
        name: Unique actor name.
        color: Palette name (see ``CUP_COLORS``) or RGBA.
        body_type: "dynamic", "kinematic" or "static".
        initial_pose: Initial pose (``spec.as_pose``); None or [x, y] rests it upright.
        top_radius: Outer radius at the rim (the Panda opens 8 cm: keep the middle below 4 cm).
        bottom_radius: Outer radius at the base.
        height: Total height.
        wall: Wall thickness.
        floor: Floor thickness.
        density: kg/m^3 (plastic).

    Returns:
        The ``BuiltAsset``; extra: top_radius, bottom_radius, inner_radius, rim_height,
        floor_height, nest_height.
    """
    outer = _linear(bottom_radius, top_radius, 0.0, height)
    slope = (top_radius - bottom_radius) / height
    extra = dict(
        top_radius=top_radius,
        bottom_radius=bottom_radius,
        inner_radius=top_radius - wall,
        rim_height=height,
        floor_height=floor,
        nest_height=wall / slope if slope > 0 else float("inf"),
    )
    return _container(
        scene,
        name,
        "cup",
        outer,
        lambda z: outer(z) - wall,
        height=height,
        floor=floor,
        bottom_radius=bottom_radius,
        segments=24,
        color=color,
        body_type=body_type,
        initial_pose=initial_pose,
        density=density,
        extra=extra,
    )


def build_pot(
    scene,
    name: str,
    *,
    color="dark_grey",
    body_type: str = "dynamic",
    initial_pose=None,
    radius: float = 0.085,
    height: float = 0.09,
    wall: float = 0.004,
    floor: float = 0.006,
    handle_length: float = 0.03,
    handle_color="black",
    density: float = 2700.0,
) -> BuiltAsset:
    """A cooking pot with two side handles (along +-y); ``build_lid`` fits it by default.

    Args:
        scene: The ``ManiSkillScene``.
        name: Unique actor name.
        color: Palette name or RGBA of the body.
        body_type: "dynamic", "kinematic" or "static".
        initial_pose: Initial pose (``spec.as_pose``); None or [x, y] rests it upright.
        radius: Outer radius.
        height: Height of the rim.
        wall: Wall thickness.
        floor: Floor thickness.
        handle_length: How far each handle sticks out of the wall.
        handle_color: Palette name or RGBA of the handles.
        density: kg/m^3 (aluminium).

    Returns:
        The ``BuiltAsset``; extra: radius, inner_radius, rim_height, floor_height, handle_span.
    """
    half = (0.012, handle_length / 2 + 0.004, 0.006)
    handles = [
        Part(
            "box",
            at(y=s * (radius + handle_length / 2 - 0.004), z=height - 0.015),
            size=half,
            color=handle_color,
        )
        for s in (-1, 1)
    ]
    extra = dict(
        radius=radius,
        inner_radius=radius - wall,
        rim_height=height,
        floor_height=floor,
        handle_span=2 * (radius + handle_length),
    )
    return _container(
        scene,
        name,
        "pot",
        _linear(radius, radius, 0.0, height),
        _linear(radius - wall, radius - wall, 0.0, height),
        height=height,
        floor=floor,
        bottom_radius=radius,
        segments=20,
        color=color,
        body_type=body_type,
        initial_pose=initial_pose,
        density=density,
        extra=extra,
        more_parts=handles,
    )


def _lid_shell(radius, lip_depth, z1, z2, dome_top, lip_radius, lip_in, color) -> list[Part]:
    """The lid's disc + dome and its centring lip: smooth visuals, convex collision pieces."""
    body = revolve([(0.0, lip_depth), (radius, lip_depth), (radius, z1), (dome_top, z2), (0.0, z2)])
    lip_top = lip_depth + 1e-3  # overlaps the disc so no seam shows
    lip = revolve([(lip_in, 0.0), (lip_radius, 0.0), (lip_radius, lip_top), (lip_in, lip_top)])
    pieces = [frustum_piece(radius, radius, lip_depth, z1), frustum_piece(radius, dome_top, z1, z2)]
    pieces += ring_pieces([0.0, lip_depth], [lip_radius] * 2, [lip_in] * 2, 20)
    return [
        Part("mesh", mesh=body, color=color),
        Part("mesh", mesh=lip, color=color),
        Part("convex_set", pieces=pieces),
    ]


def build_lid(
    scene,
    name: str,
    *,
    color="steel",
    body_type: str = "dynamic",
    initial_pose=None,
    radius: float = 0.089,
    thickness: float = 0.005,
    dome_height: float = 0.012,
    lip_radius: float = 0.076,
    lip_wall: float = 0.004,
    lip_depth: float = 0.012,
    knob_radius: float = 0.012,
    knob_height: float = 0.022,
    knob_color="black",
    density: float = 2700.0,
) -> BuiltAsset:
    """A pot lid: a domed disc with a knob on top and a lip underneath that centres it on the pot.

    It rests on its lip on the table and on its disc on the pot's rim. Seated on a pot, the
    lid's origin is ``spec.extra["seat_offset"]`` above the pot's rim.

    Args:
        scene: The ``ManiSkillScene``.
        name: Unique actor name.
        color: Palette name or RGBA of the lid.
        body_type: "dynamic", "kinematic" or "static".
        initial_pose: Initial pose (``spec.as_pose``); None or [x, y] rests it upright.
        radius: Disc radius (a little over the pot's radius).
        thickness: Disc thickness.
        dome_height: Height of the dome above the disc.
        lip_radius: Outer radius of the lip (under the pot's inner radius).
        lip_wall: Lip thickness.
        lip_depth: How far the lip reaches below the disc.
        knob_radius: Knob radius (a top-down grasp closes on it).
        knob_height: Knob height.
        knob_color: Palette name or RGBA of the knob.
        density: kg/m^3.

    Returns:
        The ``BuiltAsset``; extra: radius, lip_radius, lip_depth, knob_radius,
        knob_top_height, seat_offset.
    """
    z1, z2 = lip_depth + thickness, lip_depth + thickness + dome_height
    lip_in = lip_radius - lip_wall
    parts = _lid_shell(radius, lip_depth, z1, z2, 2.5 * knob_radius, lip_radius, lip_in, color)
    vertical = (np.cos(np.pi / 4), 0.0, -np.sin(np.pi / 4), 0.0)  # SAPIEN cylinders run along x
    parts.append(
        Part(
            "cylinder",
            at(z=z2 + knob_height / 2 - 1e-3, q=vertical),
            size=(knob_radius, knob_height / 2 + 1e-3),
            color=knob_color,
        )
    )
    top = z2 + knob_height
    extra = dict(
        radius=radius,
        lip_radius=lip_radius,
        lip_depth=lip_depth,
        knob_radius=knob_radius,
        knob_top_height=top,
        seat_offset=top / 2 - lip_depth,
    )
    return build_compound(
        scene,
        name,
        "lid",
        parts,
        body_type=body_type,
        initial_pose=initial_pose,
        density=density,
        extra=extra,
    )


def build_basket(
    scene,
    name: str,
    *,
    color="wicker",
    body_type: str = "dynamic",
    initial_pose=None,
    radius: float = 0.12,
    bottom_radius: float = 0.105,
    height: float = 0.09,
    wall: float = 0.006,
    floor: float = 0.008,
    band_color=(0.45, 0.31, 0.16, 1.0),
    density: float = 500.0,
) -> BuiltAsset:
    """A round, slightly flared basket (the paper's bin) that holds both toys.

    Args:
        scene: The ``ManiSkillScene``.
        name: Unique actor name.
        color: Palette name or RGBA of the wall.
        body_type: "dynamic", "kinematic" or "static".
        initial_pose: Initial pose (``spec.as_pose``); None or [x, y] rests it upright.
        radius: Outer radius at the rim.
        bottom_radius: Outer radius at the base.
        height: Rim height.
        wall: Wall thickness.
        floor: Floor thickness.
        band_color: Colour of the woven bands drawn around the wall (visual only).
        density: kg/m^3.

    Returns:
        The ``BuiltAsset``; extra: radius, inner_radius, bottom_radius, inner_bottom_radius,
        rim_height, floor_height.
    """
    outer = _linear(bottom_radius, radius, 0.0, height)
    bands = []
    for frac in (0.3, 0.6, 0.97):
        z0, z1 = frac * height - 0.005, min(frac * height + 0.005, height)
        ring = revolve(
            [
                (outer(z0) - 1e-3, z0),
                (outer(z0) + 2e-3, z0),
                (outer(z1) + 2e-3, z1),
                (outer(z1) - 1e-3, z1),
            ]
        )
        bands.append(Part("mesh", mesh=ring, color=band_color))
    extra = dict(
        radius=radius,
        inner_radius=radius - wall,
        bottom_radius=bottom_radius,
        inner_bottom_radius=bottom_radius - wall,
        rim_height=height,
        floor_height=floor,
    )
    return _container(
        scene,
        name,
        "basket",
        outer,
        lambda z: outer(z) - wall,
        height=height,
        floor=floor,
        bottom_radius=bottom_radius,
        segments=24,
        color=color,
        body_type=body_type,
        initial_pose=initial_pose,
        density=density,
        extra=extra,
        more_parts=bands,
    )
