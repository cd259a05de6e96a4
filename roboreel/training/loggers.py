"""Where training metrics go (`conf/logger/*.yaml`).

`JsonlLogger` (``logger=none``) writes ``metrics.jsonl`` in the run's own folder and
nothing anywhere else; `WandbLogger` (``logger=wandb``, offline unless ``WANDB_MODE``
says otherwise) does the same and also logs to Weights & Biases.
"""

from __future__ import annotations

import json
from pathlib import Path

METRICS = "metrics.jsonl"


class JsonlLogger:
    """One JSON line per logged step in ``<out_dir>/metrics.jsonl`` (appended: a resumed run goes on)."""

    def __init__(self, out_dir: str | Path):
        self.path = Path(out_dir) / METRICS
        self.path.parent.mkdir(parents=True, exist_ok=True)

    def start(self, config: dict, resume_step: int) -> None:
        """Before the first step (`resume_step` > 0 when resuming)."""

    def log(self, step: int, metrics: dict) -> None:
        with open(self.path, "a") as f:
            f.write(json.dumps({"step": step, **{k: float(v) for k, v in metrics.items()}}) + "\n")

    def finish(self) -> None:
        """After the last step."""


class WandbLogger(JsonlLogger):
    """`JsonlLogger` plus a wandb run (its files under the run's folder)."""

    def __init__(self, out_dir: str | Path, project: str = "roboreel", mode: str = "offline",
                 entity: str | None = None, name: str | None = None):
        super().__init__(out_dir)
        self.project, self.mode, self.entity, self.name = project, mode, entity, name
        self.run = None

    def start(self, config: dict, resume_step: int) -> None:
        import wandb

        self.run = wandb.init(project=self.project, entity=self.entity, name=self.name, mode=self.mode,
                              dir=str(self.path.parent), config=config, resume="allow")

    def log(self, step: int, metrics: dict) -> None:
        super().log(step, metrics)
        if self.run is not None:
            self.run.log(dict(metrics), step=step)

    def finish(self) -> None:
        if self.run is not None:
            self.run.finish()


def read_metrics(out_dir: str | Path) -> list[dict]:
    """The logged metrics, one dict per step; for a step logged twice (a resumed run) the last."""
    path = Path(out_dir) / METRICS
    rows: dict[int, dict] = {}
    if path.is_file():
        for line in path.read_text().splitlines():
            if line.strip():
                row = json.loads(line)
                rows[row["step"]] = row
    return [rows[k] for k in sorted(rows)]


def plot_loss(out_dir: str | Path, keys=("loss",)) -> Path | None:
    """``<out_dir>/loss.png``: the logged losses against the step."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = read_metrics(out_dir)
    if not rows:
        return None
    fig, ax = plt.subplots(figsize=(6, 3.5))
    names = [k for k in rows[-1] if k != "step" and (k in keys or k.startswith("loss_"))]
    for k in names:
        ax.plot([r["step"] for r in rows if k in r], [r[k] for r in rows if k in r], label=k, lw=1)
    ax.set_xlabel("step"), ax.set_ylabel("loss"), ax.set_yscale("log"), ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path = Path(out_dir) / "loss.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
