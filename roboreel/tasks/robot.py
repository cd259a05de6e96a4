"""The RoboReel Panda: ManiSkill's Panda with the wrist camera, in two visual variants.

`roboreel_panda` renders ManiSkill's full visual meshes (about 135k triangles, which
dominate CPU render time); `roboreel_panda_lowpoly` renders each link with that link's own
collision geometry (meshes and boxes, with their origins), measured 3-4x faster on a CPU.
Physics, kinematics and planning are identical: only `<visual>` elements differ. Which
variant rendered a result is recorded in every record (`versions.robot_visuals`).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import torch
from mani_skill import PACKAGE_ASSET_DIR
from mani_skill.agents.registration import register_agent
from mani_skill.agents.robots.panda.panda import Panda
from mani_skill.utils import common, sapien_utils

_SOURCE_URDF = Path(PACKAGE_ASSET_DIR) / "robots/panda/panda_v3.urdf"  # has the camera mount
ROBOT_UIDS = {"original": "roboreel_panda", "lowpoly": "roboreel_panda_lowpoly"}
# Colours of the real arm: white links, grey hand, dark fingers and camera.
_LINK_RGBA = {"panda_leftfinger": "0.15 0.15 0.15 1", "panda_rightfinger": "0.15 0.15 0.15 1",
              "panda_hand": "0.85 0.85 0.85 1", "camera_link": "0.2 0.2 0.22 1"}
_DEFAULT_RGBA = "0.93 0.93 0.93 1"


def cache_dir() -> Path:
    """The folder where roboreel writes generated files (URDFs, meshes)."""
    return Path(os.environ.get("ROBOREEL_CACHE", Path.home() / ".cache" / "roboreel"))


def lowpoly_urdf(source: Path = _SOURCE_URDF) -> Path:
    """Write (once) and return a copy of the Panda URDF whose visuals are its collision shapes."""
    # One file per source URDF: the cache is shared by every checkout and venv on the
    # machine, and the mesh paths written below point into this source's install.
    tag = hashlib.sha1(f"{source.resolve()}:{source.stat().st_mtime_ns}".encode()).hexdigest()[:10]
    out = cache_dir() / "robots" / f"{source.stem}_lowpoly-{tag}.urdf"
    if out.exists():
        return out
    tree = ET.parse(source)
    for link in tree.getroot().iter("link"):
        collisions = link.findall("collision")
        if not collisions:
            continue
        for visual in link.findall("visual"):
            link.remove(visual)
        for col in collisions:
            vis = ET.SubElement(link, "visual")
            for child in col:
                vis.append(_copy(child))
            mat = ET.SubElement(vis, "material", name=f"{link.get('name')}_flat")
            ET.SubElement(mat, "color", rgba=_LINK_RGBA.get(link.get("name"), _DEFAULT_RGBA))
    out.parent.mkdir(parents=True, exist_ok=True)
    for mesh in tree.getroot().iter("mesh"):
        # Relative to the new file: mplib joins mesh paths onto the URDF's folder, absolute or not.
        target = (source.parent / mesh.get("filename")).resolve()
        mesh.set("filename", os.path.relpath(target, out.parent.resolve()))
    tmp = out.with_suffix(f".{os.getpid()}.tmp")
    tree.write(tmp)
    (out.with_suffix(".srdf")).write_text(source.with_suffix(".srdf").read_text())
    os.replace(tmp, out)
    return out


def _copy(elem: ET.Element) -> ET.Element:
    new = ET.Element(elem.tag, dict(elem.attrib))
    new.text, new.tail = elem.text, elem.tail
    for child in elem:
        new.append(_copy(child))
    return new


def held_contacts(agent):
    """`agent.contacts_held()` for a RoboReel Panda (`ForceFirstGraspCheck`); a no-op for any other agent."""
    return getattr(agent, "contacts_held", contextlib.nullcontext)()


class ForceFirstGraspCheck:
    """ManiSkill's `Panda.is_grasping`, with the contact forces asked first and read in one pass.

    A grasp needs both fingers pushing on the object with `min_force`; on most steps of most
    rollouts neither does, and ManiSkill still builds both finger links' 4x4 poses and two contact
    angles in per-env torch ops. On the CPU it also reads the scene's contacts twice, filtering
    the whole list in Python for each finger: on a CPU the two together were about half of a pick
    task's step (scripts/bench_grasp.py). Here the contacts are read once and both fingers' pairs
    collected in one pass, summed by ManiSkill's own `compute_total_impulse`; where no sub-env has
    both forces the answer is already False, anywhere else ManiSkill's angle test is applied to the
    same forces (its method would read the contacts twice more: a fifth of an oracle stack_cups
    step, spent on every step the hand holds a cup). Inside `contacts_held` (one `evaluate`, where
    the scene does not move) the contacts and their bodies are read once for every object asked:
    stack_cups asks about three cups a step. Every answer is ManiSkill's (tested on grasping and
    free steps, and on committed rollouts).
    """

    _held = None  # [(contact, body, body)] while `contacts_held` is open

    @contextlib.contextmanager
    def contacts_held(self):
        """Read the scene's contacts once for every `is_grasping` asked until the block ends (the
        scene must not step inside it). A no-op on the GPU simulation."""
        if self.scene.gpu_sim_enabled or self._held is not None:
            yield
            return
        self._held = self._contacts()
        try:
            yield
        finally:
            self._held = None

    def is_grasping(self, object, min_force=0.5, max_angle=85):  # noqa: A002  (ManiSkill's signature)
        left, right = self._finger_forces(object)
        lpush, rpush = torch.linalg.norm(left, axis=1) >= min_force, torch.linalg.norm(right, axis=1) >= min_force
        pushed = lpush & rpush
        if not bool(pushed.any()):
            return pushed
        # ManiSkill's test (Panda.is_grasping): each force within max_angle of its finger's opening direction
        ldirection = self.finger1_link.pose.to_transformation_matrix()[..., :3, 1]
        rdirection = -self.finger2_link.pose.to_transformation_matrix()[..., :3, 1]
        lflag = lpush & (torch.rad2deg(common.compute_angle_between(ldirection, left)) <= max_angle)
        rflag = rpush & (torch.rad2deg(common.compute_angle_between(rdirection, right)) <= max_angle)
        return lflag & rflag

    def _contacts(self) -> list:
        """[(contact, body, body)] of the scene as it is now, or as `contacts_held` holds them."""
        if self._held is not None:
            return self._held
        return [(c, *c.bodies) for c in self.scene.px.get_contacts()]

    def _finger_forces(self, object) -> tuple[torch.Tensor, torch.Tensor]:  # noqa: A002
        """Both fingers' contact forces on `object`, (N, 3) each, as `scene.get_pairwise_contact_forces`."""
        scene = self.scene
        if scene.gpu_sim_enabled:
            return (scene.get_pairwise_contact_forces(self.finger1_link, object),
                    scene.get_pairwise_contact_forces(self.finger2_link, object))
        # ManiSkill's get_pairwise_contacts for both fingers in one pass. It compares the bodies'
        # entities; a SAPIEN entity holds one rigid body, so comparing the bodies is the same test
        # without two property reads a contact (80 contacts on stack_cups: 330 -> 120 us).
        target = object._bodies[0]
        fingers = (self.finger1_link._bodies[0], self.finger2_link._bodies[0])
        pairs = ([], [])
        for contact, first, second in self._contacts():
            for finger, found in zip(fingers, pairs, strict=True):
                if first == finger and second == target:
                    found.append((contact, True))
                elif first == target and second == finger:
                    found.append((contact, False))
        return tuple(common.to_tensor(sapien_utils.compute_total_impulse(found))[None, :] / scene.px.timestep
                     for found in pairs)


class ParsedOnce:
    """ManiSkill's agent loading, with the URDF parsed once a process instead of on every reconfigure.

    An exact bank restore rebuilds the scene, and ManiSkill re-reads and re-parses the robot's
    URDF into an articulation builder each time: about 40 % of a pick_cube restore on a CPU
    (scripts/bench_runner.py, section 4). The builder is plain data (links, joints, shapes,
    materials; SAPIEN's physical and render materials are not tied to a scene), so it is kept
    and built into each new scene. Replays stay bit-identical
    (tests/test_banks.py::test_a_robot_built_from_the_kept_urdf_replays_bit_identically).
    ManiSkill's own loading still runs where its other branches apply (one robot per sub-scene,
    several agents).
    """

    _builders: dict = {}

    def _load_articulation(self, initial_pose=None):
        if self.build_separate or self._agent_idx is not None or self.urdf_path is None:
            return super()._load_articulation(initial_pose)
        path = Path(self.urdf_path)
        key = (type(self).__name__, str(path), path.stat().st_mtime_ns)
        builder = ParsedOnce._builders.get(key)
        if builder is None:
            builder = ParsedOnce._builders[key] = self._parse_urdf()
        builder.set_scene(self.scene)
        builder.scene_idxs, builder.initial_pose = None, initial_pose  # build() fills both in
        self.robot = builder.build()
        self.robot_link_names = [link.name for link in self.robot.get_links()]

    def _parse_urdf(self):
        """ManiSkill's loader, set up as `BaseAgent._load_articulation` sets it up."""
        loader = self.scene.create_urdf_loader()
        loader.name, loader.fix_root_link = self.uid, self.fix_root_link
        loader.load_multiple_collisions_from_file = self.load_multiple_collisions
        loader.disable_self_collisions = self.disable_self_collisions
        if self.urdf_config is not None:
            config = sapien_utils.parse_urdf_config(self.urdf_config)
            sapien_utils.check_urdf_config(config)
            sapien_utils.apply_urdf_config(loader, config)
        return loader.parse(str(self.urdf_path))["articulation_builders"][0]

    @property
    def _controller_configs(self):
        # BaseAgent reads this property twice an init and Panda deep-copies ~12 modes each time:
        # made once an agent (once a restore). Not shared between agents: ManiSkill pops keys
        # from the dict it is given.
        if "_configs_once" not in self.__dict__:
            self._configs_once = super()._controller_configs
        return self._configs_once


@register_agent()
class RoboReelPanda(ParsedOnce, ForceFirstGraspCheck, Panda):
    """Franka Panda with ManiSkill's full visual meshes and the wrist camera mount."""

    uid = ROBOT_UIDS["original"]
    urdf_path = str(_SOURCE_URDF)


@register_agent()
class RoboReelPandaLowPoly(ParsedOnce, ForceFirstGraspCheck, Panda):
    """Franka Panda rendered with its collision geometry as visuals (fast CPU rendering)."""

    uid = ROBOT_UIDS["lowpoly"]

    def __init__(self, *args, **kwargs):
        self.urdf_path = str(lowpoly_urdf())
        super().__init__(*args, **kwargs)


def urdf_for(robot_uids: str) -> str:
    """The URDF an agent of `robot_uids` loads (for planning without an env: same kinematics)."""
    if robot_uids == ROBOT_UIDS["lowpoly"]:
        return str(lowpoly_urdf())
    return str(_SOURCE_URDF)
