"""Procedural builders for every RoboReel object, and loaders for real mesh / URDF files.

Every builder has the signature ``build_x(scene, name, *, color=..., body_type=...,
initial_pose=None, **sizes) -> BuiltAsset``, so a task config picks one (or a real file)
with ``_target_`` and the task calls it with its scene::

    objects:
      bowl:
        _target_: roboreel.assets.meshes.build_bowl     # or roboreel.assets.files.mesh_actor
        radius: 0.075

    build = hydra.utils.instantiate(cfg.objects.bowl, _partial_=True)
    bowl = build(self.scene, "bowl", initial_pose=pose)   # BuiltAsset(entity, spec)
"""

from roboreel.assets.catalog import ASSET_BUILDERS, get_builder
from roboreel.assets.distractor_pool import DISTRACTOR_POOL, build_distractor
from roboreel.assets.spec import AssetSpec, BuiltAsset

__all__ = [
    "ASSET_BUILDERS",
    "DISTRACTOR_POOL",
    "AssetSpec",
    "BuiltAsset",
    "build_distractor",
    "get_builder",
]
