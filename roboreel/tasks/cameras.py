"""The calibrated cameras of the RoboReel rig and their intrinsics.

Poses come from the paper's ArUco calibration (metres, table centre at the origin, all
cameras looking at the table centre). The paper gives no intrinsics: the front / left /
right cameras use the vertical field of view of the RealSense L515 colour sensor, the
egocentric stand-in (a person's head across the table) that of the D435, and the wrist
camera that of the D405 mounted on the Panda's hand. Every value here is a default that a
task or a suite can override by config; `intrinsics()` is the one place K is derived.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

TABLE_CENTRE = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class CameraSpec:
    """One camera: where it is, where it looks, and its vertical field of view.

    Attributes:
        eye: camera position in the world frame (metres).
        target: the point it looks at.
        fovy_deg: vertical field of view in degrees.
        up: the up vector handed to look-at; a camera looking straight down needs one
            that is not parallel to its view direction.
        mount: a robot link name to mount the camera on (then eye/target are ignored and
            the camera sits at the link's frame), or None for a fixed camera.
    """

    eye: tuple[float, float, float] = (0.4, 0.0, 0.6)
    target: tuple[float, float, float] = TABLE_CENTRE
    fovy_deg: float = 43.0
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    mount: str | None = None


L515_FOVY_DEG = 43.0  # RealSense L515 colour sensor: 70 x 43 degrees
D435_FOVY_DEG = 42.0  # RealSense D435 colour sensor: 69 x 42 degrees
D405_FOVY_DEG = 58.0  # RealSense D405 (wrist): 87 x 58 degrees
# (width, height) of the robot cameras where nothing names one: neither the config nor the
# checkpoint of the policy evaluated (roboreel.protocol.visuals).
DEFAULT_CAMERA_SIZE = (224, 224)

DEFAULT_CAMERAS: dict[str, CameraSpec] = {
    "front": CameraSpec(eye=(0.4, 0.0, 0.6), fovy_deg=L515_FOVY_DEG),
    "left": CameraSpec(eye=(0.4, 0.4, 0.6), fovy_deg=L515_FOVY_DEG),
    "right": CameraSpec(eye=(0.4, -0.4, 0.6), fovy_deg=L515_FOVY_DEG),
    # Straight down: look-at needs an up vector that is not (0, 0, 1).
    "overhead": CameraSpec(eye=(0.0, 0.0, 0.6), fovy_deg=L515_FOVY_DEG, up=(1.0, 0.0, 0.0)),
    "egocentric": CameraSpec(eye=(0.6, 0.0, 0.75), fovy_deg=D435_FOVY_DEG),
    "hand": CameraSpec(fovy_deg=D405_FOVY_DEG, mount="camera_link"),
}


def camera_specs(overrides: dict | None = None) -> dict[str, CameraSpec]:
    """The default cameras with per-camera field overrides applied (from config)."""
    specs = dict(DEFAULT_CAMERAS)
    for name, fields in (overrides or {}).items():
        base = specs.get(name, CameraSpec())
        specs[name] = CameraSpec(**{**base.__dict__, **{k: _tuple(v) for k, v in fields.items()}})
    return specs


def _tuple(v):
    return tuple(v) if isinstance(v, list | tuple) else v


def intrinsics(width: int, height: int, fovy_deg: float) -> np.ndarray:
    """The 3x3 pinhole intrinsics of a camera with square pixels and a centred principal point."""
    fy = (height / 2.0) / np.tan(np.deg2rad(fovy_deg) / 2.0)
    return np.array([[fy, 0.0, width / 2.0], [0.0, fy, height / 2.0], [0.0, 0.0, 1.0]])


def look_at_matrix(spec: CameraSpec) -> np.ndarray:
    """Camera-to-world 4x4 in SAPIEN's convention (x forward, y left, z up)."""
    eye, target, up = (np.asarray(v, dtype=float) for v in (spec.eye, spec.target, spec.up))
    forward = target - eye
    forward /= np.linalg.norm(forward)
    left = np.cross(up, forward)
    left /= np.linalg.norm(left)
    true_up = np.cross(forward, left)
    mat = np.eye(4)
    mat[:3, 0], mat[:3, 1], mat[:3, 2], mat[:3, 3] = forward, left, true_up, eye
    return mat


def project(points_world: np.ndarray, cam_to_world: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Project world points (N, 3) to pixel coordinates (N, 2) of a SAPIEN-convention camera."""
    world_to_cam = np.linalg.inv(cam_to_world)
    p = points_world @ world_to_cam[:3, :3].T + world_to_cam[:3, 3]
    # SAPIEN camera: x forward, y left, z up -> OpenCV: x right, y down, z forward.
    cv = np.stack([-p[:, 1], -p[:, 2], p[:, 0]], axis=1)
    uv = cv @ K.T
    return uv[:, :2] / uv[:, 2:3]
