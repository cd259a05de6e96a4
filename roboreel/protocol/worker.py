"""What one process needs to run rollouts of a run: env(s), policy, bank, demos.

The serial executor makes one `RolloutWorker` in the job's process; the workers executor
one in each worker process; the gpu executor one over ManiSkill's GPU sub-envs. Each
turns planned rollouts into `RolloutRecord`s through the same `RolloutLoop`, so the
executor never changes a record (tested).
"""

from __future__ import annotations

import gc
import importlib.metadata
import logging
from collections.abc import Iterable, Iterator

from hydra.errors import InstantiationException
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

import roboreel
import roboreel.assets  # noqa: F401  (imported here, before freeze_gc, not first by the env build)
from roboreel.demos.dataset import BlankDemo
from roboreel.policies.base import Episode, as_batched
from roboreel.protocol.cell import RolloutSpec, shown_task
from roboreel.protocol.identity import horizon, run_label, suite_distract
from roboreel.protocol.records import RolloutRecord
from roboreel.protocol.rollout import RolloutLoop
from roboreel.protocol.simenvs import CPUEnvs
from roboreel.protocol.videos import Clip, FrameRecorder
from roboreel.results.manifest import code_commit
from roboreel.tasks.criteria import STRICT_VERSION
from roboreel.tasks.distractors import DISTRACTOR_VERSION

log = logging.getLogger("roboreel")
# Libraries a learned policy's numbers depend on: their versions go into every record.
STACK = ("torch", "lerobot", "transformers")


def build(node, **kwargs):
    """`hydra.utils.instantiate`, re-raising the constructor's own error (not Hydra's wrapper).

    Our errors (a missing bank, an unknown name) carry the fix in their message; Hydra's
    InstantiationException would bury it under its own text.
    """
    try:
        return instantiate(node, **kwargs)
    except InstantiationException as exc:
        cause = exc.__cause__
        if cause is None:
            raise
        cause.add_note(f"(while building {node.get('_target_', node)} from the config)")
        raise cause from None


def stack_versions() -> dict:
    out = {}
    for name in STACK:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    return out


def freeze_gc() -> None:
    """Collect, then move every object alive now (imports, the config, the policy) out of the
    collector's reach. Called before each env is built, so no scene of a live env is frozen.

    ManiSkill's reconfigure, which every exact restore runs, ends with a full
    `gc.collect()`. With torch, sapien and mani_skill loaded that walks about 300,000
    objects: measured 170 of a restore's 280 ms on pick_cube. After the freeze it walks
    only what was made since (the scenes), which it still collects. Once a process was not
    enough: a job's imports after the first freeze (the policy's module, the env's) stayed
    in every walk, about 50,000 objects, 20 ms a restore (scripts/bench_runner.py). Nor was
    it for a process's first job: what the env build and the records' versions import on
    first use (the assets; the code-commit reader, with roboreel.results' pandas and scipy)
    came after its freeze, about 49,000 objects and 44 ms a restore, so this module imports
    them. The collect first frees the scenes of a job that ended, so they are not frozen.
    """
    gc.collect()
    gc.freeze()


def build_env(cfg: DictConfig, cameras, **overrides):
    """The task's env as the config describes it (one CPU sub-env unless overridden)."""
    assets = {k: build(v) for k, v in (cfg.task.assets or {}).items()}
    env_kwargs = OmegaConf.to_container(cfg.task.env_kwargs, resolve=True)
    filmed = saved_videos(cfg) > 0
    if filmed and not cameras:
        # A policy that reads no image is filmed by the render camera: small, not ManiSkill's 512 px.
        from roboreel.protocol.videos import render_camera_size

        env_kwargs["human_render_camera_configs"] = render_camera_size(cfg.env.camera_width, cfg.env.camera_height)
    overrides.setdefault("render", bool(cameras) or filmed)
    overrides.setdefault("sensors_on_demand", camera_render(cfg) == "on_demand")
    return build(cfg.env, task=cfg.task.id, cameras=list(cameras), distract=suite_distract(cfg.suite),
                 max_episode_steps=horizon(cfg), criterion=OmegaConf.select(cfg, "task.criterion", default="paper"),
                 env_kwargs=env_kwargs, assets=assets, **overrides)


CAMERA_RENDERS = ("on_demand", "every_step")


def camera_render(cfg: DictConfig) -> str:
    """`eval.camera_render`: `on_demand` (the cameras are rendered when the policy, a filmed rollout or
    the recorder reads them) or `every_step` (ManiSkill's way: the reference the first is tested against)."""
    value = str(OmegaConf.select(cfg, "eval.camera_render", default="on_demand"))
    if value not in CAMERA_RENDERS:
        raise ValueError(f"eval.camera_render={value!r}: expected one of {', '.join(CAMERA_RENDERS)}")
    return value


def saved_videos(cfg: DictConfig) -> int:
    """`eval.save_videos`: how many rollouts of a run are filmed (0 when the config predates the key)."""
    return int(OmegaConf.select(cfg, "eval.save_videos", default=0) or 0)


class RolloutWorker:
    """Builds a run's env, policy, bank and demos in this process and runs rollouts.

    Args:
        cfg: the job's composed config.
        template: the per-run fields of every record (cell, identity, config hash, executor).
        envs: a ready `CPUEnvs` / `GPUEnvs` factory `(cfg, cameras) -> envs`; one CPU env by default.
    """

    def __init__(self, cfg: DictConfig, template: dict, envs=None):
        self.cfg, self.task, self.template = cfg, cfg.task.id, dict(template)
        self.label, distract = run_label(cfg), suite_distract(cfg.suite)
        self.bank = build(cfg.bank, task=self.task, distract=distract)
        self.policy = as_batched(build(cfg.policy.model))
        self._demos: dict = {}
        self.watch = cfg.suite.demo_condition is not None and self.policy.uses_demo
        freeze_gc()
        if envs is None:
            envs = lambda c, cams: CPUEnvs([build_env(c, cams)], cams)  # noqa: E731
        self.envs = envs(cfg, tuple(self.policy.cameras))
        self.spec = self.envs.spec(self.task, horizon(cfg))
        self.policy.setup(self.spec)
        self.action_space = self.spec.action_space()
        self.versions = self._versions()
        self._stand_in: dict[int, bool | None] = {}
        save = saved_videos(cfg)
        self.recorder = FrameRecorder(self.envs, save, self.spec.control_freq) if save else None

    def demos(self, task: str):
        """The evaluation demos of `task` in the suite's condition (a shuffled run shows other tasks')."""
        if task not in self._demos:
            self._demos[task] = build(self.cfg.demos, task=task, condition=self.cfg.suite.demo_condition)
        return self._demos[task]

    def prepare_demos(self, keys: dict[str, list[int]]) -> None:
        """Open (after rendering any missing stand-ins) the demos a run shows: task -> ids."""
        if self.watch:
            for task, ids in keys.items():
                self.demos(task).prepare(sorted(ids))

    def _versions(self) -> dict:
        import mani_skill
        import sapien

        u = self.envs.unwrapped(0)
        return dict(roboreel=roboreel.__version__, code_commit=code_commit(), mani_skill=mani_skill.__version__, sapien=sapien.__version__,
                    **stack_versions(), bank_sha256=self.bank.sha256, env_version=u.ENV_VERSION,
                    robot_visuals="lowpoly" if u.robot_uids.endswith("lowpoly") else "original",
                    **({"distractor_version": DISTRACTOR_VERSION} if self.bank.distract else {}),
                    **({"strict_version": STRICT_VERSION} if u.criterion == "strict" else {}),
                    **{f"policy_{k}": v for k, v in self.policy.provenance().items()})

    def episode(self, spec: RolloutSpec, i: int) -> Episode:
        entry = self.bank.entry(spec.bank_entry)
        demo = self.demos(spec.demo_task or self.task).open(spec.demo_id) if self.watch and spec.demo_id is not None else None
        self._stand_in[spec.rollout] = None if demo is None else bool(demo.stand_in)
        if demo is not None and spec.demo_mode == "blank":
            demo = BlankDemo(demo)
        return Episode(task=self.task, description=self.cfg.task.description, demo=demo,
                       action_space=self.action_space, seed=entry.seed,
                       env=self.envs.unwrapped(i) if self.policy.privileged else None,
                       info=dict(suite=self.label, run=spec.run, rollout=spec.rollout, bank_entry=spec.bank_entry))

    def run(self, specs: Iterable[RolloutSpec], refill: bool = True) -> Iterator[RolloutRecord]:
        """Run the planned rollouts; yield each record as its rollout finishes."""
        # Judged only where the scene can judge another task than its own (the cube tasks): elsewhere the
        # shown task of a paired run is the task itself, and its verdict the success column again.
        judges_others = len(self.envs.unwrapped(0).judged_tasks()) > 1
        loop = RolloutLoop(self.envs, self.policy, self.bank.entry, self.episode,
                           stop_on_success=self.cfg.eval.stop_on_success, refill=refill, recorder=self.recorder,
                           shown_task=(lambda spec: shown_task(spec, self.task)) if judges_others else None)
        for spec, out in loop.run(specs):
            yield RolloutRecord(
                **self.template, run=spec.run, rollout=spec.rollout, bank_entry=spec.bank_entry,
                demo_id=spec.demo_id, demo_task=spec.demo_task, demo_mode=spec.demo_mode, demo_stand_in=self._stand_in.pop(spec.rollout, None),
                **vars(out), sim_backend=self.envs.sim_backend, num_envs=self.envs.num_envs,
                versions=dict(self.versions, bank_entry_sha256=self.bank.entry_sha256(spec.bank_entry)))

    def clip(self, rollout: int) -> Clip | None:
        """The frames of a finished rollout that `eval.save_videos` films, handed over once (else None).

        An executor takes it right after the rollout's record, so at most the rollouts in flight
        hold frames.
        """
        return self.recorder.take(rollout) if self.recorder is not None else None

    def close(self) -> None:
        for part in (getattr(self, "policy", None), getattr(self, "envs", None)):
            if part is not None:
                part.close()
