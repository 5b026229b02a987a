"""Model and training settings, and the two presets.

``paper`` is Section 4.2 as written. ``tiny`` is our own CPU-sized variant
(the paper has none): the same architecture, narrower and shallower, with
patch 8 so a 64x64 map still has 64 tokens, and lighter head convolutions;
it trains on MP in about an hour on two CPU cores.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields, replace

from ..core.errors import InputError
from ..core.numbers import is_integer

#: The encoder backbones ``ModelConfig.backbone`` can name (Table 4).
BACKBONES = ("kansformer", "vit", "mamba")


@dataclass(frozen=True)
class ModelConfig:
    image_size: int = 64            # training map size (positional embedding grid)
    patch_size: int = 16
    dim: int = 384
    depth: int = 12
    heads: int = 6                  # attention backbones only
    backbone: str = "kansformer"    # or "vit": an MLP instead of the KAN layer; or "mamba": Vision Mamba
    mlp_ratio: float = 4.0          # vit backbone only
    grid_size: int = 5
    spline_order: int = 3
    drop_path: float = 0.1
    head_hidden: int = 3072
    head_out: int = 768
    conv_channels: tuple = (64, 32, 3)
    delta: float = 1e-6             # the min-max normalisation's delta
    student_dim: int = 768          # projection of s_i to the teacher's width
    mask_channel: bool = False      # ours: M as a second input channel beside Î (network.py)
    head_skip: bool = False         # ours: the head's convolutions also see the input (head.py)

    @property
    def input_channels(self) -> int:
        """Channels of the network's input: Î, and M with ``mask_channel``."""
        return 2 if self.mask_channel else 1

    def to_dict(self) -> dict:
        values = asdict(self)
        values["conv_channels"] = list(self.conv_channels)
        return values

    @classmethod
    def from_dict(cls, values: dict) -> ModelConfig:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise InputError(f"model settings have unknown keys: {', '.join(unknown)}")
        values = dict(values)
        if "conv_channels" in values:
            try:
                values["conv_channels"] = tuple(values["conv_channels"])
            except TypeError:
                raise InputError(f"model settings: conv_channels must be a list of integers, "
                                 f"got {values['conv_channels']!r}") from None
        config = cls(**values)
        config.check()
        return config

    def check(self) -> None:
        """Refuse settings no network can be built or run with (a model file
        is input like any other: its settings are checked before use)."""
        def fail(message: str) -> None:
            raise InputError(f"model settings: {message}")

        for name in ("image_size", "patch_size", "dim", "depth", "heads", "grid_size", "spline_order",
                     "head_hidden", "head_out", "student_dim"):
            value = getattr(self, name)
            if not is_integer(value) or not 1 <= value <= 1 << 16:
                fail(f"{name} must be an integer in 1..65536, got {value!r}")
        if self.image_size % self.patch_size:
            fail(f"image_size {self.image_size} is not a multiple of patch_size {self.patch_size}")
        if self.backbone != "mamba" and self.dim % self.heads:
            fail(f"dim {self.dim} is not a multiple of heads {self.heads}")
        if self.backbone not in BACKBONES:
            fail(f"backbone must be one of {', '.join(BACKBONES)}, got {self.backbone!r}")
        for name, low, high in (("mlp_ratio", 0.0, 64.0), ("drop_path", 0.0, 1.0), ("delta", 0.0, 1.0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not low <= value <= high:
                fail(f"{name} must be a number in [{low:g}, {high:g}], got {value!r}")
        if not self.delta > 0:
            fail(f"delta must be > 0 (it keeps the normalisation from dividing by zero), got {self.delta!r}")
        if not self.conv_channels or not all(is_integer(c) and 1 <= c <= 1 << 16 for c in self.conv_channels):
            fail(f"conv_channels must be integers in 1..65536, got {list(self.conv_channels)!r}")
        for name in ("mask_channel", "head_skip"):
            if not isinstance(getattr(self, name), bool):
                fail(f"{name} must be true or false, got {getattr(self, name)!r}")


@dataclass(frozen=True)
class TrainConfig:
    batch_size: int = 32
    epochs: int = 500
    patience: int = 20              # stop when val BCE has not improved this many epochs
    lr: float = 1e-4
    min_lr: float = 1e-6
    warmup_epochs: float = 1.0
    weight_decay: float = 0.04      # cosine from weight_decay to weight_decay_end
    weight_decay_end: float = 0.4
    mask_ratio: tuple = (0.15, 0.20)
    mask_group: tuple = (4, 16)     # side lengths of the masked rectangles, in cells
    reconstruction_weight: float = 1.0   # lambda
    perceptual_weight: float = 0.1       # alpha
    contrastive_weight: float = 0.1      # beta
    temperature: float = 0.2             # tau
    seed: int = 39
    mixed_precision: bool = True    # on GPU only
    max_train_maps: int = 0         # 0 = all; a cap for quick runs
    max_val_maps: int = 0           # 0 = all
    maps_per_epoch: int = 0         # 0 = every train map; else a fresh random subset each epoch
    grid_update_every: int = 0      # steps between KAN grid updates; 0 = never
    # ours (the paper's loss is the masked cells' BCE alone, all three at their defaults):
    visible_weight: float = 0.0     # weight of the BCE over the visible cells beside the masked cells' BCE
    unmasked_fraction: float = 0.0  # share of each batch's maps fed with no mask at all
    select_by: str = "val_bce"      # or "val_unmasked_mse": what picks the best epoch and stops early

    def to_dict(self) -> dict:
        values = asdict(self)
        values["mask_ratio"] = list(self.mask_ratio)
        values["mask_group"] = list(self.mask_group)
        return values

    @classmethod
    def from_dict(cls, values: dict) -> TrainConfig:
        values = dict(values)
        for key in ("mask_ratio", "mask_group"):
            if key in values:
                values[key] = tuple(values[key])
        return cls(**{k: v for k, v in values.items() if k in {f.name for f in fields(cls)}})


@dataclass(frozen=True)
class Preset:
    model: ModelConfig
    train: TrainConfig = field(default_factory=TrainConfig)


PRESETS = {
    "paper": Preset(ModelConfig(), TrainConfig(grid_update_every=1000)),
    "tiny": Preset(
        ModelConfig(patch_size=8, dim=64, depth=4, heads=4, head_hidden=256, head_out=128,
                    conv_channels=(16, 8, 3), student_dim=768),
        TrainConfig(batch_size=64, epochs=20, patience=4, lr=1e-3, min_lr=1e-5, warmup_epochs=0.5,
                    maps_per_epoch=14400, weight_decay=0.02, weight_decay_end=0.1, max_val_maps=2000),
    ),
}
# ``general``: the bundled model's settings, ``tiny`` with our options on
# (docs/model.md, "Training the bundled model", has the ablation behind them).
PRESETS["general"] = Preset(
    replace(PRESETS["tiny"].model, mask_channel=True, head_skip=True, conv_channels=(16, 16, 8, 3)),
    replace(PRESETS["tiny"].train, visible_weight=1.0, unmasked_fraction=0.25, select_by="val_unmasked_mse",
            epochs=40, patience=6),
)


def get_preset(name: str, *, backbone: str | None = None, epochs: int | None = None) -> Preset:
    """A preset by name, with the command line's overrides applied."""
    if name not in PRESETS:
        raise InputError(f"unknown preset {name!r}; use one of: {', '.join(PRESETS)}")
    preset = PRESETS[name]
    model, train = preset.model, preset.train
    if backbone is not None:
        if backbone not in BACKBONES:
            raise InputError(f"unknown backbone {backbone!r}; use {', '.join(BACKBONES[:-1])} or {BACKBONES[-1]}")
        model = replace(model, backbone=backbone)
    if epochs is not None:
        if epochs < 1:
            raise InputError(f"--epochs must be >= 1, got {epochs}")
        train = replace(train, epochs=epochs)
    return Preset(model, train)
