"""Content-addressed cache for generated mesh files (visual meshes, convex-piece sets).

Files live under ``$ROBOREEL_CACHE`` (default ``~/.cache/roboreel/assets``). A file's name is
the hash of its content, so a change to a generator can never serve a stale file, and
several processes may generate the same asset at once (each writes to a private temporary
file and renames it into place).
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import trimesh

DEFAULT_CACHE = "~/.cache/roboreel/assets"


def cache_dir() -> Path:
    """The folder generated asset files are written to (``$ROBOREEL_CACHE`` or the default)."""
    return Path(os.environ.get("ROBOREEL_CACHE", DEFAULT_CACHE)).expanduser()


def _digest(arrays: Sequence[np.ndarray]) -> str:
    h = hashlib.sha1()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(str(a.shape).encode())
        h.update(np.round(a, 7).tobytes() if a.dtype.kind == "f" else a.tobytes())
    return h.hexdigest()[:16]


def _write_once(path: Path, export) -> str:
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{os.getpid()}-{path.name}")
        export(tmp)
        os.replace(tmp, path)
    return str(path)


def visual_mesh_file(kind: str, mesh: trimesh.Trimesh) -> str:
    """Write a visual mesh (OBJ, with normals) to the cache once; return its path."""
    key = _digest([mesh.vertices, mesh.faces])
    return _write_once(
        cache_dir() / f"{kind}-visual-{key}.obj",
        lambda p: mesh.export(p, file_type="obj", include_normals=True),
    )


def cached_file(name: str) -> str | None:
    """Path of a cached file by name, or None when it has not been written yet."""
    path = cache_dir() / name
    return str(path) if path.exists() else None


def convex_set_file(kind: str, pieces: Sequence[np.ndarray], key: str | None = None) -> str:
    """Write convex pieces (each an (n, 3) vertex array) as one OBJ, one object per piece.

    SAPIEN's ``add_multiple_convex_collisions_from_file`` turns each object of the file into
    one convex collision shape, so the decomposition is exactly the pieces given here.
    The file is named ``{kind}-collision-{key}.obj``; the key defaults to the content hash.
    """
    key = key or _digest(list(pieces))

    def export(path: Path) -> None:
        scene = trimesh.Scene()
        for i, verts in enumerate(pieces):
            scene.add_geometry(trimesh.convex.convex_hull(verts), geom_name=f"piece_{i}")
        scene.export(path, file_type="obj")

    return _write_once(cache_dir() / f"{kind}-collision-{key}.obj", export)
