"""Write the key manifest of openpi's JAX pi0.5 checkpoint (``params/``), read from openpi's code.

The manifest (the path and shape of every parameter in ``gs://openpi-assets/checkpoints/pi05_base``'s
orbax ``params`` tree) is what `baselines.pi05.openpi_weights` maps onto LeRobot's layout and so
onto our model; it is facts, not code, so it is committed and the loader's test needs neither
JAX nor the weights.

It is read from the real code at a pinned commit of an openpi checkout: that commit's
``src/openpi`` is extracted to a temporary folder, ``Pi0Config(pi05=True)`` (gemma_2b +
gemma_300m, So400m/14, action_dim 32: what pi05_base was trained with) builds the model under
``nnx.eval_shape`` (nothing allocated), and its ``nnx.Param`` state is flattened with ``/``, as
openpi's ``restore_params`` returns it. It runs in an environment with openpi's JAX stack
(its pins: jax 0.5.3, flax 0.10.2, orbax-checkpoint 0.11.13, numpy < 2); PyTorch is not needed:
the modules openpi imports only for its PyTorch port are stubbed.

    pip install "jax[cpu]==0.5.3" flax==0.10.2 orbax-checkpoint==0.11.13 jaxtyping==0.2.36 \\
        beartype==0.19.0 einops augmax safetensors "numpy<2"
    python scripts/openpi_manifest.py /path/to/openpi [--commit SHA] \\
        [--out baselines/pi05/manifests/openpi_pi05_base.json]
"""

from __future__ import annotations

import argparse
import io
import json
import subprocess
import sys
import tarfile
import tempfile
import types
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def extract(openpi: Path, commit: str) -> Path:
    """openpi's ``src/`` at `commit`, in a temporary folder (the checkout is left as it is)."""
    tar = subprocess.run(["git", "-C", str(openpi), "archive", commit, "src"], check=True, capture_output=True).stdout
    root = Path(tempfile.mkdtemp())
    tarfile.open(fileobj=io.BytesIO(tar)).extractall(root)
    return root / "src"


def stub_pytorch_port() -> None:
    """openpi's model module imports its PyTorch port (and torch) for `load_pytorch`; unused here."""
    try:
        import torch  # noqa: F401
    except ImportError:  # names only: no torch code runs while shapes are read
        for name in ("torch", "torch.nn", "torch.nn.functional"):
            module = types.ModuleType(name)
            module.__path__ = []
            module.Tensor = type("Tensor", (), {})
            sys.modules[name] = module
    port = types.ModuleType("openpi.models_pytorch.pi0_pytorch")
    port.PI0Pytorch = None
    sys.modules.setdefault("openpi.models_pytorch", types.ModuleType("openpi.models_pytorch"))
    sys.modules["openpi.models_pytorch.pi0_pytorch"] = port


def param_shapes(**config) -> dict[str, list[int]]:
    import jax
    from flax import nnx, traverse_util
    from openpi.models import pi0_config

    model = nnx.eval_shape(pi0_config.Pi0Config(**config).create, jax.random.key(0))
    pure = nnx.state(model, nnx.Param).to_pure_dict()
    flat = traverse_util.flatten_dict(pure, sep="/")
    return {k: [int(d) for d in v.shape] for k, v in sorted(flat.items())}


def pinned_openpi(description: str, out: Path) -> argparse.Namespace:
    """Parse ``openpi [--commit SHA] [--out PATH]``, then make that commit's openpi importable."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("openpi", type=Path, help="a git checkout of Physical-Intelligence/openpi")
    parser.add_argument("--commit", default="HEAD")
    parser.add_argument("--out", type=Path, default=out)
    args = parser.parse_args()
    args.commit = subprocess.run(["git", "-C", str(args.openpi), "rev-parse", args.commit], check=True,
                                 capture_output=True, text=True).stdout.strip()
    sys.path.insert(0, str(extract(args.openpi, args.commit)))
    stub_pytorch_port()
    return args


def main() -> None:
    args = pinned_openpi(__doc__.splitlines()[0], REPO / "baselines/pi05/manifests/openpi_pi05_base.json")
    commit = args.commit
    keys = param_shapes(pi05=True)
    out = {"layout": "openpi_pi05_jax", "checkpoint": "gs://openpi-assets/checkpoints/pi05_base (params/, orbax)",
           "source": f"Physical-Intelligence/openpi@{commit}: src/openpi/models/pi0.py, gemma.py, siglip.py "
                     "(Pi0Config(pi05=True) under nnx.eval_shape)",
           "count": len(keys), "keys": keys}
    args.out.write_text(json.dumps(out, indent=1) + "\n")
    print(f"{len(keys)} parameters ({sum(_numel(s) for s in keys.values()) / 1e9:.3f} B) -> {args.out}")


def _numel(shape) -> int:
    n = 1
    for d in shape:
        n *= d
    return n


if __name__ == "__main__":
    main()
