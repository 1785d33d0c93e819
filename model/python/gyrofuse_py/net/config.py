"""The network's sizes: one definition, two presets (``full``, the authors' channel widths, and
``mobile``, reduced width and input size for a phone CPU through tract)."""

from __future__ import annotations

import argparse
from dataclasses import asdict, dataclass, field

from .layers import COST_NORMALISATIONS, INPUT_NORMALISATIONS


STATES = ("residual", "flow")
"""What :class:`NetConfig` ``state`` may be."""

HD_MASKS = ("fusion", "free")
"""What :class:`NetConfig` ``hd_mask`` may be."""


@dataclass(frozen=True)
class NetConfig:
    """Every shape choice of :class:`gyrofuse_py.net.model.GyroFlowPlus`.

    ``encoder`` lists the output channels of the pyramid levels 1/2, 1/4, …, 1/2^L; decoding
    runs from the coarsest level to 1/4. ``input_size`` is ``(height, width)`` of the exported
    graph (both multiples of 2^L). ``fused_floor`` is, per decoded level from coarse to fine, the
    lower bound ``s`` of the SGF fusion map ``M = s + (1 − s)·sigmoid(h)`` (the weight of the
    fused flow; ``1 − M`` is the weight of the gyro field): the paper's constrained intervals,
    with the released code's values (0 at the coarse levels, 0.75 at the finest).
    ``cost_readout`` adds to every level's estimate the soft-argmax of its cost volume, scaled by
    a learned gain per level that starts at 0 (:class:`gyrofuse_py.net.model.CostReadout`);
    checkpoints from before it existed load with it off. ``cost_normalisation`` and
    ``input_normalisation`` are :data:`gyrofuse_py.net.layers.COST_NORMALISATIONS` and
    :data:`~gyrofuse_py.net.layers.INPUT_NORMALISATIONS`; their defaults are what older
    checkpoints were trained with.
    ``hd_level`` is the decoded level (index from coarse, 0-based) where the homography decoder
    runs; its homography field replaces the gyro field at the finer levels, as in the paper.
    ``hd_flow_input`` gives the HD the decoder's residual over the gyro field at its level, beside
    the features (off: the released code's inputs; the checkpoints from before it load with it off).
    ``hd_gain`` multiplies the HD's last layer: its pooled features are a few hundredths, and
    at 1 its weights would have to grow far past what Adam's steps reach in a training for the
    HD to move the camera's field by a pixel (docs/network.md, "The homography decoder does not
    learn"); older checkpoints load with 1. ``hd_mask`` is where the HD looks: ``fusion``, the
    released code's ``1 −`` the fusion map refined by ``±hd_mask_refine`` (which closes where the
    fusion map takes the image, as it does wherever the gyro field is wrong), or ``free``, a mask
    of its own from the features that starts open.
    ``hd_rebase`` re-expresses the carried residual over the gyro field plus the HD's field once
    the HD has run, so that the finer levels start from the flow the HD's level reached. Off (the
    older checkpoints' graph), a residual that already holds the camera's motion is added to an
    HD field that holds it too: the flow's loss then pushes the HD back to zero whenever it
    learns (docs/network.md, "The homography decoder does not learn").
    ``map_evidence`` gives every fusion map, beside the two frames' features, the features'
    correlation under the gyro field's warp at the nine nearest displacements: where the gyro
    field is right it peaks at the centre, on a mover it does not. Without it the trained map
    hardly tells the movers from the background, and the estimator learns to overshoot by the
    map's reciprocal instead (docs/network.md); older checkpoints load with it off.
    ``hd_solver`` adds to the HD's learned weights the registration step of
    :mod:`gyrofuse_py.net.registration` (robust Gauss–Newton on the frames at the input size,
    no weights), whose correction moves the pixels by at most ``hd_solver_trust_px`` px RMS at
    the input size; checkpoints from before it existed load with it off.
    ``hd_solver_learned`` makes that step learned (:mod:`gyrofuse_py.net.learned_registration`:
    learned features, pixel weights and shrinkage, trained through its Gauss–Newton steps;
    it starts as the weightless step); it needs ``hd_solver``.
    ``motion_search`` runs the motion search of :mod:`gyrofuse_py.net.motion_search` on the
    output flow (matching the frames around it for the independently moving objects, no
    weights); checkpoints from before it existed load with it off.

    The parts that the learning diagnosis (:mod:`gyrofuse_py.diagnostics.brakes`) takes away and adds
    back one at a time; their defaults are the graph of older checkpoints:
    ``shared_estimator`` — one flow estimator for every decoded level (UPFlow's shared decoder)
    or one per level (PWC-Net's); ``sgf`` — the Self-Guided Fusion at every level (off: the
    estimated flow goes on as it is, no fusion map); ``hd`` — the homography decoder's learned
    weights (off: its coefficients are 0 and only the registration step, if on, moves the
    camera-motion field); ``head_gain`` — the last convolution of the estimator, the context
    network, the fusion block and the upsampler drawn at this fraction of their
    initialisation (0: they start at zero, and an untrained network returns the gyro field
    exactly); ``map_gain`` — the same for the fusion map's last convolution (0: the map starts
    at its interval's middle everywhere); ``state`` — what is carried from level to level:
    ``residual`` over the gyro field (each level starts from its own gyro field plus the
    upsampled residual) or the ``flow`` itself (the coarsest level starts from the gyro field).
    """

    name: str
    encoder: tuple[int, ...]
    input_size: tuple[int, int]
    decoder_channels: int = 32
    search_range: int = 4
    estimator: tuple[int, ...] = (128, 128, 96, 64, 32)
    dense_estimator: bool = True
    context: tuple[int, ...] = (128, 128, 128, 96, 64, 32)
    context_dilations: tuple[int, ...] = (1, 2, 4, 8, 16, 1)
    fusion_block: tuple[int, ...] = (8, 16, 32, 16, 8)
    map_block: tuple[int, ...] = (32, 32, 32, 16, 8)
    fused_floor: tuple[float, ...] = (0.0, 0.0, 0.0, 0.75)
    self_guided_upsampling: bool = True
    hd_level: int = 1
    hd_rank: int = 16
    hd_mask_refine: float = 0.05
    hd_flow_input: bool = False
    hd_gain: float = 1.0
    hd_mask: str = "fusion"
    hd_rebase: bool = False
    map_evidence: bool = False
    cost_readout: bool = False
    cost_normalisation: str = "image"
    input_normalisation: str = "none"
    hd_solver: bool = False
    hd_solver_trust_px: float = 0.5
    hd_solver_learned: bool = False
    motion_search: bool = False
    shared_estimator: bool = True
    sgf: bool = True
    hd: bool = True
    head_gain: float = 0.0
    map_gain: float = 1.0
    state: str = "residual"
    extra: dict = field(default_factory=dict)

    @property
    def levels(self) -> int:
        """Number of encoder levels L (the coarsest is 1/2^L)."""
        return len(self.encoder)

    @property
    def decoded_levels(self) -> int:
        """Number of decoder passes: 1/2^L up to 1/4."""
        return self.levels - 1

    def validate(self) -> None:
        """Raises ``ValueError`` naming the first inconsistent field."""
        if self.levels < 3:
            raise ValueError(f"{self.name}: at least 3 encoder levels, not {self.levels}")
        if len(self.fused_floor) != self.decoded_levels:
            raise ValueError(
                f"{self.name}: fused_floor has {len(self.fused_floor)} values for "
                f"{self.decoded_levels} decoded levels"
            )
        if not 0 <= self.hd_level < self.decoded_levels:
            raise ValueError(f"{self.name}: hd_level {self.hd_level} outside 0..{self.decoded_levels - 1}")
        if len(self.context) != len(self.context_dilations):
            raise ValueError(f"{self.name}: context widths and dilations differ in length")
        step = 2**self.levels
        h, w = self.input_size
        if h % step or w % step:
            raise ValueError(f"{self.name}: input {h}x{w} is not a multiple of {step}")
        if self.cost_normalisation not in COST_NORMALISATIONS:
            raise ValueError(f"{self.name}: cost_normalisation {self.cost_normalisation!r} not in {COST_NORMALISATIONS}")
        if self.input_normalisation not in INPUT_NORMALISATIONS:
            raise ValueError(f"{self.name}: input_normalisation {self.input_normalisation!r} not in {INPUT_NORMALISATIONS}")
        if self.hd_solver_learned and not self.hd_solver:
            raise ValueError(f"{self.name}: hd_solver_learned needs hd_solver")
        if not self.hd_solver_trust_px > 0.0:
            raise ValueError(f"{self.name}: hd_solver_trust_px must be > 0, not {self.hd_solver_trust_px}")
        if self.state not in STATES:
            raise ValueError(f"{self.name}: state {self.state!r} not in {STATES}")
        if self.hd_mask not in HD_MASKS:
            raise ValueError(f"{self.name}: hd_mask {self.hd_mask!r} not in {HD_MASKS}")
        if any(not 0.0 <= s < 1.0 for s in self.fused_floor):
            raise ValueError(f"{self.name}: fused_floor values must lie in [0, 1)")

    def to_dict(self) -> dict:
        """A JSON-able copy (stored in checkpoints and in the ONNX metadata)."""
        return asdict(self)

    @staticmethod
    def from_dict(values: dict) -> "NetConfig":
        """The inverse of :meth:`to_dict`."""
        tuples = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}
        return NetConfig(**tuples)


FULL = NetConfig(
    name="full",
    encoder=(16, 32, 64, 96, 128, 192),
    input_size=(576, 768),
    fused_floor=(0.0, 0.0, 0.0, 0.0, 0.75),
    hd_level=2,
    hd_solver=True,
    hd_solver_trust_px=1.0,
    motion_search=True,
    shared_estimator=False,
    head_gain=0.1,
    map_gain=0.0,
)
"""The authors' widths (REFERENCE §3): 6 encoder levels, dense estimator 128-128-96-64-32, context
128-128-128-96-64-32, SGF fusion/map blocks as released, HD at 1/16, input 768×576; the HD's
registration step on, its trust region 1 px (the mobile's 0.5 px at twice the width); the
motion search on (at 1/4 of the input, about the mobile's 192 px width); the learning fixes of
the mobile size (below)."""

MOBILE = NetConfig(
    name="mobile",
    encoder=(16, 24, 32, 48, 64),
    input_size=(288, 384),
    decoder_channels=24,
    estimator=(64, 48, 32),
    dense_estimator=False,
    context=(48, 48, 32, 32, 16),
    context_dilations=(1, 2, 4, 8, 1),
    fused_floor=(0.0, 0.0, 0.0, 0.75),
    self_guided_upsampling=False,
    hd_level=1,
    hd_rank=16,
    input_normalisation="local",
    hd_solver=True,
    hd_solver_trust_px=0.5,
    motion_search=True,
    shared_estimator=False,
    head_gain=0.1,
    map_gain=0.0,
)
"""The phone size: 5 encoder levels (to 1/32), 24 decoder channels, a plain (not dense)
estimator, bilinear upsampling, input 384×288 (0.48 of 800×600), the frames' local contrast as
the encoder's input, the HD's registration step (trust region 0.5 px at 384×288, chosen on the
validation split), the motion search; see docs/network.md for the measurements these choices rest on."""

PRESETS = {c.name: c for c in (FULL, MOBILE)}
"""Presets by name."""


OVERRIDABLE = ("cost_readout", "cost_normalisation", "input_normalisation", "search_range", "hd_mask_refine",
               "hd_solver", "hd_solver_trust_px", "motion_search", "shared_estimator", "sgf", "hd", "head_gain",
               "map_gain", "state", "fused_floor", "hd_flow_input", "hd_gain", "hd_mask", "hd_rebase",
               "hd_level", "map_evidence", "hd_solver_learned")
"""The fields ``--set KEY=VALUE`` may change (scalars, and ``fused_floor`` as a comma-separated
list of one value per decoded level, whose change keeps the preset's shapes consistent)."""


def parse_override(text: str) -> tuple[str, object]:
    """``KEY=VALUE`` of ``--set`` as ``(key, value)``, the value converted to the field's type
    (``true``/``false`` for booleans); ``ValueError`` naming the problem otherwise."""
    key, sep, raw = text.partition("=")
    if not sep or key not in OVERRIDABLE:
        raise ValueError(f"--set {text!r}: expected KEY=VALUE with KEY one of {', '.join(OVERRIDABLE)}")
    kind = type(getattr(MOBILE, key))
    if kind is tuple:
        try:
            return key, tuple(float(v) for v in raw.split(","))
        except ValueError:
            raise ValueError(f"--set {text!r}: {key} takes comma-separated numbers") from None
    if kind is bool:
        if raw not in ("true", "false"):
            raise ValueError(f"--set {text!r}: {key} is true or false")
        return key, raw == "true"
    try:
        return key, kind(raw)
    except ValueError:
        raise ValueError(f"--set {text!r}: {key} takes a {kind.__name__}") from None


def override_argument(text: str) -> str:
    """``argparse`` type of ``--set``: ``text`` itself once :func:`parse_override` accepts it."""
    try:
        parse_override(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    return text


def add_override_argument(parser: argparse.ArgumentParser) -> None:
    """``--set KEY=VALUE`` (repeatable) on ``parser``: the overrides :func:`preset` takes."""
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", type=override_argument,
                        help="change one field of the size's NetConfig (config.OVERRIDABLE), e.g. cost_normalisation=image")


def preset(name: str, input_size: tuple[int, int] | None = None, overrides: list[str] | None = None) -> NetConfig:
    """The preset ``name`` (``full`` or ``mobile``), optionally at another input size and with
    ``overrides`` (``KEY=VALUE`` strings, :func:`parse_override`)."""
    if name not in PRESETS:
        raise ValueError(f"unknown network size {name!r} (known: {', '.join(PRESETS)})")
    values = PRESETS[name].to_dict()
    if input_size is not None:
        values["input_size"] = tuple(input_size)
    return with_overrides(values, overrides)


def with_overrides(values: dict, overrides: list[str] | None) -> NetConfig:
    """The validated config of ``values`` (a :meth:`NetConfig.to_dict`, e.g. a checkpoint's)
    with ``overrides`` (``KEY=VALUE`` strings, :func:`parse_override`) applied."""
    values = dict(values)
    for text in overrides or []:
        key, value = parse_override(text)
        values[key] = value
    cfg = NetConfig.from_dict(values)
    cfg.validate()
    return cfg
