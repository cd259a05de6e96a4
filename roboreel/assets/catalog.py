"""Every asset builder by name, so a config or a script can pick one with a string.

A task config usually names a builder directly with ``_target_`` (see ``roboreel.assets``);
this registry is for code that takes a name (the distractor mixin, the preview test) and
answers an unknown name with the list of known ones.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

from roboreel.assets.articulations import build_drawer_cabinet, build_toaster
from roboreel.assets.distractor_pool import DISTRACTOR_BUILDERS
from roboreel.assets.files import mesh_actor, urdf_articulation
from roboreel.assets.meshes import (
    build_basket,
    build_bowl,
    build_cup,
    build_lid,
    build_plate,
    build_pot,
)
from roboreel.assets.primitives import build_cube
from roboreel.assets.toys import build_elephant_toy, build_panda_toy

ASSET_BUILDERS: dict[str, Callable] = {
    "cube": build_cube,
    "bowl": build_bowl,
    "plate": build_plate,
    "cup": build_cup,
    "red_cup": partial(build_cup, color="red"),
    "dark_blue_cup": partial(build_cup, color="dark_blue"),
    "light_blue_cup": partial(build_cup, color="light_blue"),
    "pot": build_pot,
    "lid": build_lid,
    "basket": build_basket,
    "panda_toy": build_panda_toy,
    "elephant_toy": build_elephant_toy,
    "drawer_cabinet": build_drawer_cabinet,
    "toaster": build_toaster,
    **{f"distractor_{kind}": fn for kind, fn in DISTRACTOR_BUILDERS.items()},
    "mesh_file": mesh_actor,
    "urdf_file": urdf_articulation,
}

# Builders that need files named in their arguments (they have no procedural default).
FILE_BUILDERS = ("mesh_file", "urdf_file")


def get_builder(name: str) -> Callable:
    """The builder registered under ``name``: call it as ``builder(scene, actor_name, **kwargs)``.

    Args:
        name: A key of ``ASSET_BUILDERS``.

    Returns:
        The builder.

    Raises:
        KeyError: Unknown name; the message lists every known name.
    """
    try:
        return ASSET_BUILDERS[name]
    except KeyError:
        raise KeyError(
            f"unknown asset builder {name!r}; known: {', '.join(sorted(ASSET_BUILDERS))}"
        ) from None
