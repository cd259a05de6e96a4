"""Every asset builds, rests upright where its spec says, and its joints / springs work.

One small ManiSkill scene (no robot, a ground plane as the table top at z = 0) holds every
builder's asset, a few stacked pairs that check the spec's heights (lid on pot, bowl on
plate, nested cups), a mesh loaded from an OBJ file and an articulation from a URDF. It is
built once per module and simulated for one second; the tests read the settled state.
"""

from __future__ import annotations

import os
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import sapien
import torch
import trimesh
from hydra.utils import instantiate
from mani_skill.envs.sapien_env import BaseEnv
from mani_skill.sensors.camera import CameraConfig
from mani_skill.utils import sapien_utils
from mani_skill.utils.building.ground import build_ground
from mani_skill.utils.registration import register_env
from mani_skill.utils.structs.types import SimConfig

from roboreel.assets import DISTRACTOR_POOL, AssetSpec, BuiltAsset, build_distractor, get_builder
from roboreel.assets.catalog import ASSET_BUILDERS, FILE_BUILDERS

os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp/xdg")
os.environ.setdefault("MS_SKIP_ASSET_DOWNLOAD_PROMPT", "1")

SIM_FREQ = 150
DROP = 0.02  # dynamic objects start this far above their resting height
PREVIEW = Path("/tmp/assets_preview.png")

# asset name -> (registry name, builder kwargs, (x, y)); rows are spaced by footprints
LAYOUT = {
    "cube": ("cube", {}, (-0.35, -0.45)),
    "bowl": ("bowl", {}, (-0.35, -0.27)),
    "plate": ("plate", {}, (-0.35, -0.05)),
    "red_cup": ("red_cup", {}, (-0.35, 0.15)),
    "dark_blue_cup": ("dark_blue_cup", {}, (-0.35, 0.27)),
    "light_blue_cup": ("light_blue_cup", {}, (-0.35, 0.39)),
    "pot": ("pot", {}, (-0.05, -0.45)),
    "lid": ("lid", {}, (-0.05, -0.22)),
    "basket": ("basket", {}, (-0.05, 0.03)),
    "panda_toy": ("panda_toy", {}, (-0.05, 0.24)),
    "elephant_toy": ("elephant_toy", {}, (-0.05, 0.38)),
    "drawer_cabinet": ("drawer_cabinet", {}, (0.45, -0.30)),
    "toaster": ("toaster", {}, (0.35, 0.15)),
    **{
        f"d_{k}": (f"distractor_{k}", {}, (-0.62, -0.4 + 0.2 * i))
        for i, k in enumerate(DISTRACTOR_POOL)
    },
}
ARTICULATED = ("drawer_cabinet", "toaster")
# what a task config holds: a builder (or a real file) picked by _target_, sizes as values
HYDRA_CUP = {
    "_target_": "roboreel.assets.meshes.build_cup",
    "color": "light_blue",
    "top_radius": 0.035,
}
HYDRA_MESH = {
    "_target_": "roboreel.assets.files.mesh_actor",
    "upright_q": [0.7071068, 0.7071068, 0.0, 0.0],
    "scale": [1.0, 1.0, 1.0],
    "color": [0.1, 0.6, 0.2, 1.0],
}


@register_env("RoboReelAssetTest-v0", max_episode_steps=10)
class AssetTestEnv(BaseEnv):
    """Every asset on a bare ground plane, no robot."""

    SUPPORTED_REWARD_MODES = ["none"]

    def __init__(self, *args, obj_path: str, urdf_path: str, **kwargs):
        self.obj_path, self.urdf_path = obj_path, urdf_path
        self.init_qpos: dict[str, float] = {}
        self.built: dict[str, BuiltAsset] = {}
        self.start: dict[str, sapien.Pose] = {}
        self.expected_z: dict[str, float] = {}
        self.kinds: set[str] = set()
        super().__init__(*args, robot_uids="none", **kwargs)

    @property
    def _default_sim_config(self):
        return SimConfig(sim_freq=SIM_FREQ, control_freq=30)

    @property
    def _default_sensor_configs(self):
        return []

    @property
    def _default_human_render_camera_configs(self):
        pose = sapien_utils.look_at(eye=[-1.15, 0.0, 0.95], target=[0.05, 0.0, 0.0])
        return CameraConfig("preview", pose, 256, 256, np.deg2rad(55), 0.01, 10)

    def _load_scene(self, options: dict):
        build_ground(self.scene)
        for name, (kind, kwargs, (x, y)) in LAYOUT.items():
            self.built[name] = self._build(kind, name, x, y, **kwargs)
        self._load_stacks()
        self._load_drawer_toy()
        self._load_files()

    def _build(self, kind, name, x, y, lift=None, **kwargs) -> BuiltAsset:
        """Build at (x, y) resting upright; dynamic ones start DROP higher, distractors 5 cm up."""
        built = get_builder(kind)(self.scene, name, initial_pose=[x, y], **kwargs)
        self.kinds.add(kind)
        if lift is None:
            lift = 0.0 if kind in ARTICULATED else 0.05 if kind.startswith("distractor_") else DROP
        self.start[name] = sapien.Pose(
            p=[x, y, built.spec.rest_z + lift], q=list(built.spec.upright_q)
        )
        return built

    def _place_on(self, kind, name, xy, z_of, **kwargs) -> None:
        """Build an object and drop it from 5 mm above the height ``z_of(spec)`` predicts."""
        built = get_builder(kind)(self.scene, name, initial_pose=list(xy), **kwargs)
        self.kinds.add(kind)
        z = z_of(built.spec)
        self.start[name] = sapien.Pose(p=[*xy, z + 0.005])
        self.built[name], self.expected_z[name] = built, z

    def _load_stacks(self):
        """Pairs whose settled heights check the spec's extra (lid seat, plate floor, nesting)."""
        for kind, name, xy, kw in [
            ("pot", "stack_pot", (0.75, -0.35), {}),
            ("plate", "stack_plate", (0.75, 0.0), {}),
            ("cup", "stack_cup_low", (0.75, 0.3), {"color": "dark_blue"}),
        ]:
            self.built[name] = self._build(kind, name, *xy, lift=0.0, **kw)
        pot, plate, low = (
            self.built[n].spec.extra for n in ("stack_pot", "stack_plate", "stack_cup_low")
        )
        self._place_on(
            "lid", "stack_lid", (0.75, -0.35), lambda s: pot["rim_height"] + s.extra["seat_offset"]
        )
        self._place_on(
            "bowl", "stack_bowl", (0.75, 0.0), lambda s: plate["floor_height"] + s.rest_z
        )
        self._place_on(
            "cup",
            "stack_cup_high",
            (0.75, 0.3),
            lambda s: low["nest_height"] + s.rest_z,
            color="red",
        )

    def _load_drawer_toy(self):
        """A panda toy resting in the front of the bottom drawer, which starts fully open."""
        cab = self.built["drawer_cabinet"].spec
        link, joint = cab.extra["task_drawer_link"], cab.extra["task_drawer_joint"]
        open_q = cab.extra["drawer_qlimits"][joint][1]
        box = cab.extra["drawer_inner_boxes"][link]
        toy = get_builder("panda_toy")(self.scene, "drawer_toy", initial_pose=[0.0, 0.9])
        local = np.array(box["center"]) - [box["half_size"][0] - 0.045, 0.0, 0.0]
        p = (
            np.array(self.start["drawer_cabinet"].p)
            + cab.extra["drawer_origins"][link]
            + open_q * np.array(cab.extra["open_direction"])
            + local
        )
        p[2] = (
            self.start["drawer_cabinet"].p[2]
            + cab.extra["drawer_floor_z"][link]
            + toy.spec.rest_z
            + 0.003
        )
        self.built["drawer_toy"], self.start["drawer_toy"] = toy, sapien.Pose(p=list(p))
        self.init_qpos[joint] = open_q

    def _build_with(self, build, name, x, y) -> BuiltAsset:
        """Build with a Hydra-instantiated partial builder, as a task would, and drop it."""
        built = build(self.scene, name, initial_pose=[x, y])
        self.start[name] = sapien.Pose(
            p=[x, y, built.spec.rest_z + DROP], q=list(built.spec.upright_q)
        )
        return built

    def _load_files(self):
        """A cup and a mesh file chosen by Hydra configs, the OBJ and the URDF directly."""
        build = instantiate(HYDRA_CUP, _partial_=True)
        self.built["hydra_cup"] = self._build_with(build, "hydra_cup", 0.45, 0.5)
        build = instantiate({**HYDRA_MESH, "visual_path": self.obj_path}, _partial_=True)
        self.built["hydra_mesh"] = self._build_with(build, "hydra_mesh", 0.45, 0.65)
        self.built["mesh_file"] = self._build(
            "mesh_file", "mesh_file", 0.75, 0.55, visual_path=self.obj_path, color="red"
        )
        self.built["urdf_file"] = get_builder("urdf_file")(
            self.scene, "urdf_file", urdf_path=self.urdf_path, initial_pose=[0.75, -0.65]
        )

    def get_state_dict(self):
        # ManiSkill 3.0.1 reads the (absent) agent's controller state here
        return self.scene.get_sim_state()

    def _initialize_episode(self, env_idx: torch.Tensor, options: dict):
        # after scene setup (which resets every object to its build pose), as a task would
        for name, pose in self.start.items():
            entity = self.built[name].entity
            getattr(entity, "set_root_pose" if hasattr(entity, "qpos") else "set_pose")(pose)
        cabinet = self.built["drawer_cabinet"].entity
        qpos = torch.zeros(cabinet.max_dof)
        for joint, q in self.init_qpos.items():
            qpos[[j.name for j in cabinet.active_joints].index(joint)] = q
        cabinet.set_qpos(qpos)

    def evaluate(self):
        return {}

    def _get_obs_extra(self, info: dict):
        return {}


URDF = """<?xml version="1.0"?>
<robot name="slider">
  <link name="base"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision>
    <visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual></link>
  <link name="slide"><collision><geometry><box size="0.04 0.04 0.04"/></geometry></collision>
    <visual><geometry><box size="0.04 0.04 0.04"/></geometry></visual></link>
  <joint name="slide_joint" type="prismatic"><parent link="base"/><child link="slide"/>
    <origin xyz="0 0 0.07"/><axis xyz="1 0 0"/><limit lower="0" upper="0.1" effort="10" velocity="1"/></joint>
</robot>
"""


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """An OBJ (a 6 x 4 x 3 cm box exported by trimesh) and a two-link URDF."""
    root = tmp_path_factory.mktemp("asset_files")
    obj = root / "block.obj"
    trimesh.creation.box((0.06, 0.04, 0.03)).export(obj)
    urdf = root / "slider.urdf"
    urdf.write_text(URDF)
    return obj, urdf


@pytest.fixture(scope="module")
def env(files, tmp_path_factory):
    """The asset scene after one second of simulation (the unwrapped ManiSkill env)."""
    cache = tmp_path_factory.mktemp("asset_cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ROBOREEL_CACHE", str(cache))
        e = gym.make(
            "RoboReelAssetTest-v0",
            obs_mode="none",
            render_mode="rgb_array",
            obj_path=str(files[0]),
            urdf_path=str(files[1]),
        )
        e.reset(seed=0)
    settle(e.unwrapped, seconds=1.0)
    e.unwrapped.cache = cache
    yield e.unwrapped
    e.close()


def settle(env, seconds: float) -> None:
    """Step the physics only (there is no robot to control)."""
    for _ in range(int(seconds * SIM_FREQ)):
        env.scene.step()


def pose_of(built: BuiltAsset):
    """(position, wxyz quaternion) of an actor or an articulation's root, as numpy."""
    entity = built.entity
    pose = entity.root.pose if hasattr(entity, "qpos") else entity.pose
    return pose.p.numpy()[0], pose.q.numpy()[0]


def tilt_deg(q, upright_q=(1.0, 0.0, 0.0, 0.0)) -> float:
    """How far the object has tipped from upright (a spin about the vertical is no tilt)."""
    rot = sapien.Pose(q=list(q)).to_transformation_matrix()[:3, :3]
    upright = sapien.Pose(q=list(upright_q)).to_transformation_matrix()[:3, :3]
    up = rot @ upright.T @ np.array([0.0, 0.0, 1.0])
    return float(np.degrees(np.arccos(np.clip(up[2], -1.0, 1.0))))


def test_every_registered_builder_is_in_the_scene(env):
    assert set(ASSET_BUILDERS) - set(FILE_BUILDERS) <= env.kinds


@pytest.mark.parametrize(
    "name", [n for n in LAYOUT if not n.startswith("d_") and n not in ARTICULATED]
)
def test_dynamic_objects_come_to_rest_upright_at_rest_z(env, name):
    built = env.built[name]
    p, q = pose_of(built)
    start = env.start[name].p
    assert isinstance(built.spec, AssetSpec) and built.entity.px_body_type == "dynamic"
    assert abs(p[2] - built.spec.rest_z) < 0.01, (
        f"{name} rests at z={p[2]:.4f}, spec says {built.spec.rest_z:.4f}"
    )
    assert np.linalg.norm(p[:2] - start[:2]) < 0.01, f"{name} slid or rolled away"
    assert tilt_deg(q) < 3.0, f"{name} tipped over"
    assert np.linalg.norm(built.entity.linear_velocity.numpy()) < 0.01


def test_generated_meshes_are_cached_under_roboreel_cache(env):
    for kind in ("bowl", "plate", "cup", "pot", "lid", "basket", "flipped_bowl"):
        assert list(env.cache.glob(f"{kind}-visual-*.obj")), kind
        assert list(env.cache.glob(f"{kind}-collision-*.obj")), kind


def test_spec_covers_the_object(env):
    for name in LAYOUT:
        spec = env.built[name].spec
        assert all(h > 0 for h in spec.half_size), name
        assert spec.footprint_radius >= max(spec.half_size[:2]) - 1e-6, name
        assert 0.01 < 2 * spec.half_size[2] < 0.5, name


@pytest.mark.parametrize("name", ["stack_lid", "stack_bowl", "stack_cup_high"])
def test_spec_heights_predict_stacking(env, name):
    """Lid seats on the pot at seat_offset, bowl sits on the plate floor, cups nest at nest_height."""
    p, q = pose_of(env.built[name])
    assert abs(p[2] - env.expected_z[name]) < 0.006, (
        f"{name} at {p[2]:.4f}, expected {env.expected_z[name]:.4f}"
    )
    assert tilt_deg(q) < 3.0


def test_distractors_are_kinematic_and_stay_put(env):
    assert sorted(DISTRACTOR_POOL) == ["banana", "bowl", "mouse_box", "orange", "soda_can"]
    for kind in DISTRACTOR_POOL:
        name = f"d_{kind}"
        p, q = pose_of(env.built[name])
        assert env.built[name].entity.px_body_type == "kinematic"
        np.testing.assert_allclose(p, env.start[name].p, atol=1e-6)
        assert tilt_deg(q) < 1e-3


def test_build_distractor_rejects_unknown_kind(env):
    with pytest.raises(KeyError, match="banana"):
        build_distractor(env.scene, "teapot", "x")


def test_get_builder_unknown_name_lists_known_names():
    with pytest.raises(KeyError) as err:
        get_builder("nope")
    for known in ("cube", "drawer_cabinet", "toaster", "distractor_soda_can", "mesh_file"):
        assert known in str(err.value)


def joint_index(art, joint: str) -> int:
    return [j.name for j in art.active_joints].index(joint)


def test_cabinet_drawers_slide_within_their_spec_limits(env):
    built = env.built["drawer_cabinet"]
    art, extra = built.entity, built.spec.extra
    assert (
        len(extra["drawer_joints"]) >= 3 and extra["task_drawer_joint"] == extra["drawer_joints"][0]
    )
    z0, z1 = extra["lowest_drawer_z"]
    assert z0 < z1
    for joint in extra["drawer_joints"]:
        i = joint_index(art, joint)
        np.testing.assert_allclose(
            art.qlimits[0, i].numpy(), extra["drawer_qlimits"][joint], atol=1e-6
        )
        j = art.active_joints_map[joint]
        assert float(j.damping[0]) == pytest.approx(extra["joint_damping"])
        assert float(j.friction[0]) == pytest.approx(extra["joint_friction"])
    top = extra["drawer_joints"][-1]
    link = art.links_map[extra["drawer_links"][-1]]
    closed = link.pose.p.numpy()[0].copy()
    qpos = art.qpos.clone()
    qpos[0, joint_index(art, top)] = 0.12
    art.set_qpos(qpos)
    settle(env, 0.3)
    assert float(art.qpos[0, joint_index(art, top)]) == pytest.approx(
        0.12, abs=0.01
    )  # friction holds it
    moved = link.pose.p.numpy()[0] - closed
    np.testing.assert_allclose(moved, 0.12 * np.array(extra["open_direction"]), atol=0.01)


def test_handles_stick_out_for_a_gripper(env):
    extra = env.built["drawer_cabinet"].spec.extra
    for link, handle in extra["handle_centers"].items():
        front = -extra["drawer_inner_boxes"][link]["half_size"][0]  # roughly the panel's inner face
        assert handle[0] < front - 0.02, "handle must stand well out of the drawer front"


def test_toy_put_in_the_open_drawer_ends_inside_when_it_closes(env):
    """What toys_in_drawer checks: toy xy in the drawer's inner box, z between the two lowest drawers."""
    built = env.built["drawer_cabinet"]
    art, extra = built.entity, built.spec.extra
    joint = art.active_joints_map[extra["task_drawer_joint"]]
    i = joint_index(art, extra["task_drawer_joint"])
    assert float(art.qpos[0, i]) > 0.9 * extra["drawer_qlimits"][joint.name][1]  # started open
    joint.set_drive_properties(stiffness=300.0, damping=60.0)  # a stand-in for the robot's push
    settle(env, 1.5)
    lo, hi = extra["drawer_qlimits"][joint.name]
    assert float(art.qpos[0, i]) < lo + 0.5 * (hi - lo)
    link = art.links_map[extra["task_drawer_link"]]
    toy = env.built["drawer_toy"].entity.pose.p.numpy()[0]
    local = (link.pose.sp.inv() * sapien.Pose(p=toy)).p
    box = extra["drawer_inner_boxes"][extra["task_drawer_link"]]
    assert np.all(np.abs(local[:2] - box["center"][:2]) < box["half_size"][:2]), local
    root_z = pose_of(built)[0][2]
    z0, z1 = (root_z + z for z in extra["lowest_drawer_z"])
    assert z0 < toy[2] < z1


def test_toaster_lever_springs_back_up(env):
    built = env.built["toaster"]
    art, extra = built.entity, built.spec.extra
    i = joint_index(art, extra["lever_joint"])
    np.testing.assert_allclose(art.qlimits[0, i].numpy(), extra["lever_qlimits"], atol=1e-6)
    assert abs(float(art.qpos[0, i])) < 1e-3  # gravity is off on the lever: it stays up
    assert art.links_map[extra["lever_link"]].disable_gravity.all()
    qpos = art.qpos.clone()
    qpos[0, i] = extra["lever_travel"]
    art.set_qpos(qpos)
    settle(env, 1.0)
    assert float(art.qpos[0, i]) < 0.1 * extra["lever_travel"]


def test_toaster_knob_reachable_at_80_percent_travel(env):
    spec = env.built["toaster"].spec
    extra = spec.extra
    knob_top = spec.rest_z + extra["knob_center"][2] + extra["knob_half_size"][2]
    assert knob_top - 0.8 * extra["lever_travel"] > 0.06  # finger length + margin above the table
    assert 2 * extra["knob_half_size"][0] >= 0.025  # sticks out of the face


def test_mesh_file_loads_with_spec_from_its_bounds(env, files):
    built = env.built["mesh_file"]
    np.testing.assert_allclose(built.spec.half_size, (0.03, 0.02, 0.015), atol=1e-6)
    assert built.spec.extra["source"] == str(files[0])
    p, q = pose_of(built)
    assert abs(p[2] - 0.015) < 0.005 and tilt_deg(q) < 3.0


def test_hydra_config_picks_builder_and_real_file(env):
    cup = env.built["hydra_cup"]
    assert cup.spec.name == "cup" and cup.spec.extra["top_radius"] == 0.035
    mesh = env.built["hydra_mesh"]  # the 6 x 4 x 3 cm box turned 90 degrees about x
    np.testing.assert_allclose(mesh.spec.half_size, (0.03, 0.015, 0.02), atol=1e-5)
    for name in ("hydra_cup", "hydra_mesh"):
        p, q = pose_of(env.built[name])
        assert abs(p[2] - env.built[name].spec.rest_z) < 0.005, name
        assert tilt_deg(q, env.built[name].spec.upright_q) < 3.0, name


def test_urdf_articulation_spec_from_model(env):
    built = env.built["urdf_file"]
    extra = built.spec.extra
    assert extra["joints"] == ("slide_joint",)
    assert extra["joint_qlimits"]["slide_joint"] == pytest.approx((0.0, 0.1))
    assert built.spec.rest_z == pytest.approx(0.05, abs=1e-4)
    assert pose_of(built)[0][2] == pytest.approx(0.05, abs=1e-3)


def test_coacd_decomposes_a_concave_mesh(tmp_path, monkeypatch):
    pytest.importorskip("coacd", reason="coacd is an optional dependency")
    import sapien.physx as physx

    from roboreel.assets.files import coacd_pieces_file

    monkeypatch.setenv("ROBOREEL_CACHE", str(tmp_path / "cache"))
    move = trimesh.transformations.translation_matrix
    u_shape = trimesh.util.concatenate(
        [
            trimesh.creation.box((0.1, 0.02, 0.02)),
            trimesh.creation.box((0.02, 0.02, 0.08), transform=move((-0.04, 0, 0.05))),
            trimesh.creation.box((0.02, 0.02, 0.08), transform=move((0.04, 0, 0.05))),
        ]
    )
    path = tmp_path / "u.obj"
    u_shape.export(path)
    quick = dict(
        preprocess_mode="off", resolution=500, mcts_nodes=10, mcts_iterations=30, mcts_max_depth=2
    )
    out = coacd_pieces_file(str(path), **quick)
    assert coacd_pieces_file(str(path), **quick) == out  # cached
    shapes = physx.PhysxCollisionShapeConvexMesh.load_multiple(
        out, [1, 1, 1], physx.get_default_material()
    )
    assert len(shapes) >= 3


@pytest.mark.slow  # the first render compiles SAPIEN's shaders: 5-20 s on software Vulkan
def test_preview_image_of_all_assets(env):
    """Renders the scene; a person looks at /tmp/assets_preview.png to judge shapes and colours."""
    import imageio.v2 as imageio

    frame = env.render()
    img = (frame.numpy() if hasattr(frame, "numpy") else np.asarray(frame))[0]
    assert img.shape == (256, 256, 3) and img.std() > 10
    imageio.imwrite(PREVIEW, img)
    assert PREVIEW.stat().st_size > 1000


def test_lowpoly_urdf_is_per_source_and_its_meshes_exist(tmp_path, monkeypatch):
    """The cache is shared by every checkout on a machine: a copy made for one install must
    never be handed to another (a deleted clone once left every env unable to load)."""
    import shutil
    import xml.etree.ElementTree as ET

    from roboreel.tasks import robot

    monkeypatch.setenv("ROBOREEL_CACHE", str(tmp_path / "cache"))
    src = robot._SOURCE_URDF
    copy_dir = tmp_path / "other_install" / "panda"
    shutil.copytree(src.parent, copy_dir)
    a, b = robot.lowpoly_urdf(src), robot.lowpoly_urdf(copy_dir / src.name)
    assert a != b
    for out, root in ((a, src.parent), (b, copy_dir)):
        for mesh in ET.parse(out).getroot().iter("mesh"):
            target = (out.parent / mesh.get("filename")).resolve()
            assert target.exists() and root.resolve() in target.parents
