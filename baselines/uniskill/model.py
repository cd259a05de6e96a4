"""UniSkill's networks: the ISD encoder (+ its forward-dynamics stand-in) and LeRobot's
`DiffusionPolicy` conditioned on the skill as ``observation.environment_state``.

The downstream policy is LeRobot's own (`lerobot.policies.diffusion`), configured as the
paper's appendix says: two ResNet-18 + spatial-softmax encoders (front and wrist, 32
keypoints), random crops, the arm and gripper joints as state, a 1-D U-Net, DDPM-style
noise prediction sampled with DDIM, min-max action normalisation.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from baselines.uniskill.isd import ForwardDynamics, ISDEncoder, load_isd

STATE_DIMS = slice(0, 9)  # the 36-d proprio's qpos: 7 arm joints + 2 finger joints
# ResNet inputs are normalised with ImageNet's statistics (what LeRobot datasets use for
# pretrained backbones), so random and pretrained encoders see the same numbers.
IMAGENET_MEAN, IMAGENET_STD = (0.485, 0.456, 0.406), (0.229, 0.224, 0.225)


def diffusion_config(diffusion: dict, cameras, image_size: int, skill_dim: int):
    """LeRobot's `DiffusionConfig` with our features: the cameras, the 9-d state, the skill."""
    from roboreel.collect.lerobot_compat import import_diffusion_policy

    _, DiffusionConfig = import_diffusion_policy()
    from lerobot.configs.types import FeatureType, NormalizationMode, PolicyFeature

    inputs = {"observation.state": PolicyFeature(FeatureType.STATE, (9,)),
              "observation.environment_state": PolicyFeature(FeatureType.ENV, (skill_dim,))}
    for cam in cameras:
        inputs[f"observation.images.{cam}"] = PolicyFeature(FeatureType.VISUAL, (3, image_size, image_size))
    args = dict(diffusion)
    args["crop_shape"] = tuple(args["crop_shape"]) if args.get("crop_shape") else None
    args["down_dims"] = tuple(args["down_dims"])
    return DiffusionConfig(
        input_features=inputs, output_features={"action": PolicyFeature(FeatureType.ACTION, (8,))},
        # The skill is the ISD's raw output: left as it is (no statistics exist before training).
        normalization_mapping={"VISUAL": NormalizationMode.MEAN_STD, "STATE": NormalizationMode.MIN_MAX,
                               "ENV": NormalizationMode.IDENTITY, "ACTION": NormalizationMode.MIN_MAX},
        device="cpu", **args)


def dataset_stats(stats: dict, cameras) -> dict:
    """The training set's statistics in the form LeRobot's Normalize takes (it reads every
    key's "mean" to learn the array type, whatever the mode, so all four are given)."""
    def t(v, dims=slice(None)):
        return torch.as_tensor(np.asarray(v)[dims], dtype=torch.float32)

    def four(prefix, dims=slice(None)):
        return {k: t(stats[f"{prefix}_{k}"], dims) for k in ("mean", "std", "min", "max")}

    out = {"observation.state": four("proprio", STATE_DIMS), "action": four("action")}
    mean, std = t(IMAGENET_MEAN).view(3, 1, 1), t(IMAGENET_STD).view(3, 1, 1)
    for cam in cameras:
        out[f"observation.images.{cam}"] = dict(mean=mean, std=std, min=torch.zeros(3, 1, 1), max=torch.ones(3, 1, 1))
    return out


class UniSkillNet(nn.Module):
    """The ISD encoder, its forward-dynamics decoder (None when the encoder is loaded and
    frozen) and the skill-conditioned diffusion policy.

    Args:
        isd: `ISDEncoder` arguments (image_size, patch_size, width, layers, heads, skill_dim, use_depth).
        diffusion: `DiffusionConfig` fields (horizons, crop, U-Net, scheduler).
        cameras, image_size: the policy's cameras and square image size.
        stats: the training set's statistics (`TrainingSet.stats`).
        fdm_size: the resolution the stand-in decoder predicts.
        pretrained: a local ISD checkpoint; loaded, frozen, and no decoder is built.
    """

    def __init__(self, isd: dict, diffusion: dict, cameras, image_size: int, stats: dict,
                 fdm_size: int = 32, pretrained: str | None = None):
        from roboreel.collect.lerobot_compat import import_diffusion_policy

        super().__init__()
        DiffusionPolicy, _ = import_diffusion_policy()
        self.cameras, self.image_size = tuple(cameras), image_size
        self.isd = ISDEncoder(**isd)
        self.weights_note = "ISD encoder trained here with a forward-dynamics stand-in (not the released one)"
        self.fdm = None
        if pretrained:
            self.weights_note = load_isd(self.isd, pretrained)
            self.isd.requires_grad_(False)
        else:
            self.fdm = ForwardDynamics(self.isd.head.out_features, fdm_size)
        self.config = diffusion_config(diffusion, cameras, image_size, self.isd.head.out_features)
        self.policy = DiffusionPolicy(self.config, dataset_stats=dataset_stats(stats, cameras))
        self.register_buffer("mean_steps", torch.as_tensor(np.asarray(stats["mean_steps"]), dtype=torch.float32))

    @property
    def frozen_isd(self) -> bool:
        return self.fdm is None

    def skill(self, x: torch.Tensor) -> torch.Tensor:
        """(B, 2, C, H, W) two-frame windows (`isd.to_input`) -> (B, skill_dim)."""
        if x.shape[-1] != self.isd.image_size:
            x = nn.functional.interpolate(x.flatten(0, 1), size=(self.isd.image_size,) * 2, mode="area")
            x = x.view(-1, 2, *x.shape[1:])
        return self.isd(x)

    def policy_inputs(self, images: dict, state: torch.Tensor, skill: torch.Tensor) -> dict:
        """LeRobot's batch: images {cam: (B, S, H, W, 3) uint8}, state (B, S, 36), skill (B, D)."""
        batch = {f"observation.images.{c}": images[c].permute(0, 1, 4, 2, 3).float() / 255.0 for c in self.cameras}
        batch["observation.state"] = state[..., STATE_DIMS]
        batch["observation.environment_state"] = skill[:, None].expand(-1, state.shape[1], -1)
        return batch

    @torch.no_grad()
    def sample_actions(self, batch: dict, noise: torch.Tensor) -> torch.Tensor:
        """DDIM from `noise` (B, horizon, 8): the executed actions (B, n_action_steps, 8), absolute.

        LeRobot's `generate_actions` draws the noise of the whole batch from one generator;
        here each sub-env brings its own (DDIM is deterministic after it), so what one
        sub-env does never depends on the others.
        """
        p, model = self.policy, self.policy.diffusion
        batch = p.normalize_inputs(batch)
        batch["observation.images"] = torch.stack([batch[k] for k in self.config.image_features], dim=-4)
        cond = model._prepare_global_conditioning(batch)
        scheduler = model.noise_scheduler
        scheduler.set_timesteps(model.num_inference_steps)
        sample = noise.to(cond.dtype)
        for t in scheduler.timesteps:
            out = model.unet(sample, torch.full(sample.shape[:1], t, dtype=torch.long, device=sample.device),
                             global_cond=cond)
            sample = scheduler.step(out, t, sample).prev_sample
        start = self.config.n_obs_steps - 1
        actions = sample[:, start:start + self.config.n_action_steps]
        return p.unnormalize_outputs({"action": actions})["action"]
