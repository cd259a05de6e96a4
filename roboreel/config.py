"""Dataclass schemas of every config group, registered in Hydra's ConfigStore, and `build`,
which makes an object of a config node (everything is built through `_target_`).

They make a typo fail at composition (`eval.rollout=3` is an error, not a silent new
key). Free-form parts (a policy's model, a task's env kwargs and asset builders) are
typed `Any`/dicts: they are checked by the constructors they are handed to.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore
from hydra.errors import InstantiationException
from hydra.utils import instantiate
from omegaconf import MISSING


@dataclass
class TaskConfig:
    id: str = "???"
    display_name: str = "???"
    description: str = "???"
    max_episode_steps: int | None = None  # null: the horizon the task registers (stated once, there)
    paper_oracle_steps: int | None = None
    criterion: str = "paper"  # paper | strict (roboreel.tasks.criteria): one declared per run
    tags: list[str] = field(default_factory=list)
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    assets: dict[str, Any] = field(default_factory=dict)


@dataclass
class SuiteConfig:
    name: str = "???"
    description: str = ""
    distract: bool = False
    demo_condition: str | None = None
    train_condition: str | None = None
    train_source: str = "videos"
    setting: str | None = None
    settings: dict[str, bool] | None = None


@dataclass
class PolicyConfig:
    name: str = "???"
    display_name: str = "???"
    family: str = "???"  # explicit | implicit | pose_defined | reference
    order: int = 0
    tasks: list[str] | None = None
    model: Any = None
    preset: str | None = None          # a learned policy's size preset (tiny | cpu | null: the paper's)
    checkpoint: str | None = None      # learned policies: the weights evaluated (train.py writes them)
    pretrained: str | None = None      # local weights to start from (nothing is downloaded)
    allow_visual_mismatch: bool = False  # evaluate under other visuals than the training data's
    net: Any = None                    # learned policies: the architecture's arguments
    learner: Any = None                # learned policies: what train.py builds (losses, optimiser)
    cameras: Any = None                # learned policies: the robot cameras they read
    train: Any = None                  # learned policies: their paper's steps / batch (train.py's defaults)
    backend: str | None = None         # pi0.5 family: torch (in process) | openpi (a served checkpoint)
    server: Any = None                 # served policies: uri, api_key, timeouts
    planner: str | None = None         # SeeDo: vlm (the paper's row) | expert (the reference row)
    reuses: Any = None                 # {ED: WD}: a suite whose cells are another's (a policy that trains on nothing)


@dataclass
class EvalConfig:
    run: int = 0
    runs: int = 3
    rollouts: int = 20
    stop_on_success: bool = True
    progress_bar: bool = True
    executor: str = "serial"
    demo: str = "paired"  # paired | shuffled (another task's video) | blank (a black video): the ablations
    demo_pool: list[str] | None = None  # shuffled: the tasks whose videos are shown; null: the checkpoint's, else the suite's
    workers: Any = "auto"  # a count >= 1, or auto (the free cores); only for executor=workers
    save_videos: int = 0  # film the first K rollouts of each run (roboreel.protocol.videos); never changes a record
    retry_errors: bool = False  # run the policy_error / env_error rollouts again (their records kept aside)
    camera_render: str = "on_demand"  # on_demand (when read) | every_step (ManiSkill's way); never changes a record


@dataclass
class EnvConfig:
    _target_: str = "roboreel.tasks.make_env"
    camera_width: int | None = None   # null: the policy checkpoint's (roboreel.protocol.visuals), else 224
    camera_height: int | None = None
    robot_visuals: str = "auto"


@dataclass
class BankConfig:
    _target_: str = "roboreel.banks.EvaluationBank"
    data_dir: str | None = None
    verify: bool = True


@dataclass
class DemosConfig:
    _target_: str = "roboreel.protocol.demos.eval_demos"
    root: str = "${data.root}/human"
    generate_missing: bool = "${data.generate_missing}"  # type: ignore[assignment]
    cameras: list[str] = field(default_factory=lambda: ["front"])
    synth: dict[str, Any] = field(default_factory=dict)  # stand-ins: width / height / cameras null: the checkpoint's


@dataclass
class DataConfig:
    root: str = "~/.cache/roboreel/data"
    generate_missing: bool = True


@dataclass
class RoboReelConfig:
    task: TaskConfig = field(default_factory=TaskConfig)
    suite: SuiteConfig = field(default_factory=SuiteConfig)
    policy: PolicyConfig = field(default_factory=PolicyConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    env: EnvConfig = field(default_factory=EnvConfig)
    bank: BankConfig = field(default_factory=BankConfig)
    demos: DemosConfig = field(default_factory=DemosConfig)
    data: DataConfig = field(default_factory=DataConfig)
    vlm: Any = None
    logger: Any = None  # conf/logger: where a run is logged besides its run file (none | wandb)
    benchmark_tasks: str = MISSING  # comma list swept by every suite (conf/config.yaml)
    results_dir: str = "runs"
    overwrite: bool = False
    checkpoints_dir: str = "checkpoints"
    train_seed: int = 0  # the training run (train.py train.seed) whose checkpoints learned rows evaluate
    sweep: Any = None  # a paper table's sweep (sweeps/<name>.yaml): its rows, references, keep_going


@dataclass
class TrainConfig:
    steps: int = 1000
    batch_size: int = 32
    checkpoint_every: int = 500
    log_every: int = 10
    seed: int = 0
    tasks: list[str] | None = None  # null: all ten
    max_episodes: int | None = None  # robot episodes per task (null: all collected)
    task_weights: Any = None  # {task: w}: a task's steps drawn w times as often (null: alike); Any: a typed Optional[Dict] cannot be overridden from null
    demo_ids: list[int] | None = None  # human videos per task (null: the whole train split, 0-79)
    threads: int | None = None      # torch CPU threads (null: torch's default)
    grad_clip: float | None = 1.0
    out_dir: str = "${checkpoints_dir}/${policy.name}/${suite.train_condition}${roboreel.seed_dir:${train.seed}}"
    overwrite: bool = False         # true: move a checkpoint made with another config aside
    device: str = "auto"            # auto (cuda when available) | cpu | cuda
    robot_data: str = "collected"   # collected (roboreel.collect folders) | lerobot (their export)
    idle_tolerance: float | None = None  # rad: drop the robot data's idle steps (data.without_idle); null: keep all


@dataclass
class TrainAppConfig:
    suite: SuiteConfig = field(default_factory=SuiteConfig)
    policy: PolicyConfig = field(default_factory=PolicyConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    data: DataConfig = field(default_factory=DataConfig)
    logger: Any = None
    vlm: Any = None                    # the VLM client (conf/vlm): instructions of the VLM + pi0.5 row
    checkpoints_dir: str = "checkpoints"


def register_configs() -> None:
    """Register the schemas and the sweep resolver (idempotent; called by run.py and the tests)."""
    from roboreel.sweeps import register_resolvers

    register_resolvers()
    ConfigStore.instance().store(name="roboreel_schema", node=RoboReelConfig)
    ConfigStore.instance().store(name="roboreel_train_schema", node=TrainAppConfig)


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
