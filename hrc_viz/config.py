"""Typed configuration: dataclasses for every tunable, loaded from YAML and validated.

``load_config(path)`` reads ``config.yaml`` (or another file) into :class:`Config`.
The values live in ``config.yaml`` only; the dataclasses here say what each
key is, its unit and its allowed range.  An unknown key, a missing key, a wrong
type or a value out of range fails at load with a :class:`ConfigError` naming
the file, the key path, the value and what is allowed.  A file given with
``--config`` is laid over the shipped ``config.yaml``, so it may hold only the
keys it changes.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml

Vec3 = tuple[float, float, float]
Range = tuple[float, float]

DEFAULT_PATH = Path(__file__).resolve().parent.parent / "config.yaml"


# Choices that the config checks and that other modules build on, defined once:
# preprocessing: the paper's centred windows (W = 16) or causal (W = 1) (``hrc_viz.intent.models``)
PrepMode = Literal["centred", "causal"]
# transformer attention: each prefix on its own (paper), or masked in one pass
TfAttention = Literal["full", "causal"]
# the robot's slot policies (``hrc_viz.policy.POLICIES``)
PolicyName = Literal["paper", "time", "confidence", "anticipate"]


class ConfigError(ValueError):
    """A configuration file or value that cannot be used; the message names the key."""


def spec(
    unit: str = "",
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    doc: str = "",
) -> Any:
    """A dataclass field with its unit and allowed range (exclusive ``gt``/``lt``, inclusive ``ge``/``le``)."""
    return field(metadata={"unit": unit, "gt": gt, "ge": ge, "lt": lt, "le": le, "doc": doc})


# --------------------------------------------------------------------------- sections
# Values live in config.yaml only (one place for each fact); these classes say
# what each key means, its unit and its allowed range.


@dataclass(frozen=True)
class BoxConfig:
    """An axis-aligned box in the world frame."""

    center: Vec3 = spec("m")
    size: Vec3 = spec("m", gt=0.0)


@dataclass(frozen=True)
class SlotConfig:
    """One insertion slot of the casting model."""

    name: str = spec()
    position: Vec3 = spec("m")


@dataclass(frozen=True)
class RobotBaseConfig:
    """Pose of the robot's base in the world frame (rotation about world z only)."""

    position: Vec3 = spec("m")
    yaw: float = spec("rad", ge=-2 * math.pi, le=2 * math.pi)


@dataclass(frozen=True)
class WorkcellConfig:
    """Geometry of the shared workcell (see ``hrc_viz.workcell``)."""

    table_height: float = spec("m")
    start_area: BoxConfig = spec()
    goal_area: BoxConfig = spec()
    slots: list[SlotConfig] = spec(doc="in order: neighbours in this list are adjacent")
    robot_base: RobotBaseConfig = spec()
    loading_area: BoxConfig = spec()


@dataclass(frozen=True)
class LostTrackingConfig:
    """Fail-safe of the supervisor while the hand is not seen."""

    slow_after: float = spec("s", ge=0.0)
    stop_after: float = spec("s", ge=0.0)
    safe_speed: float = spec("1", ge=0.0, le=1.0)
    resume_time: float = spec("s", ge=0.0)


@dataclass(frozen=True)
class WorkerConfig:
    """The replayed worker's motions between recorded reaches."""

    place_time: float = spec("s", ge=0.0)
    return_time: float = spec("s", gt=0.0)
    approach_time: float = spec("s", gt=0.0)
    patience: float = spec("s", gt=0.0)


@dataclass(frozen=True)
class SupervisorConfig:
    """The headless loop (see ``hrc_viz.supervisor``)."""

    prediction_confidence: float = spec("1", ge=0.0, le=1.0)
    prediction_hold_samples: int = spec("samples", ge=1, le=1000)
    pick_time: float = spec("s", ge=0.0)
    place_time: float = spec("s", ge=0.0)
    arrive_tolerance: float = spec("m", gt=0.0)
    arrive_speed: float = spec("m/s", gt=0.0)
    policy: PolicyName = spec()
    slot_separation: float = spec("m", ge=0.0)
    lost_tracking: LostTrackingConfig = spec()
    resume_after_hold: float = spec("s", ge=0.0, le=10.0)
    speed_up_time: float = spec("s", ge=0.0, le=10.0)
    worker: WorkerConfig = spec()


@dataclass(frozen=True)
class IKConfig:
    """Damped-least-squares IK, one call per control step (see ``hrc_viz.robot.ik``)."""

    max_iterations: int = spec("count", ge=1, le=100)
    tolerance: float = spec("m and rad", gt=0.0)
    damping: float = spec("1", ge=0.0, le=10.0)
    manipulability_threshold: float = spec("1", gt=0.0)
    null_space_gain: float = spec("1/s", ge=0.0, le=1000.0)
    velocity_scale: float = spec("1 (share of the URDF velocity limits)", gt=0.0, le=1.0)


@dataclass(frozen=True)
class FrankyConfig:
    """A Franka driven through franky (``app.py --robot franky://HOST``, ``hrc_viz.robot.franky``)."""

    joint_stiffness: tuple[float, float, float, float, float, float, float] = spec(
        "Nm/rad", ge=0.0, le=5000.0
    )
    start_speed: float = spec(
        "1 (share of the robot's limits for the move to the start)", gt=0.0, le=1.0
    )
    reach_tolerance: float = spec("m", gt=0.0, le=0.1)
    connect_timeout: float = spec("s", gt=0.0, le=60.0)
    state_timeout: float = spec("s", gt=0.0, le=10.0)
    hold_after: float = spec("s", gt=0.0, le=1.0)
    speed_stop: float = spec("1 (share of each joint's speed limit)", gt=0.0, le=1.0)
    lead: float = spec("s", ge=0.0, le=0.5)


@dataclass(frozen=True)
class RobotConfig:
    """The simulated Franka Panda and its taught motions (see ``hrc_viz.robot``)."""

    tcp_offset: float = spec("m", ge=0.0, le=0.5)
    q_rest: tuple[float, float, float, float, float, float, float] = spec("rad")
    joint_limit_margin: float = spec("rad", ge=0.0, le=0.5)
    taught_duration: float = spec("s", gt=0.0, le=60.0)
    approach_height: float = spec("m", ge=0.0, le=0.5)
    lift: float = spec("m", ge=0.0, le=1.0)
    approach_from: float = spec("m", ge=0.0, le=1.0)
    display_mesh_cell: float = spec("m", ge=0.0, le=0.05)
    ik: IKConfig = spec()
    franky: FrankyConfig = spec()


@dataclass(frozen=True)
class DMPConfig:
    """Third-order Cartesian DMP parameters (eqs. 2-9); D = 2 sqrt(K), H = sqrt(K)."""

    K_p: float = spec("1 (phase-normalised stiffness)", gt=0.0, le=1e5)
    K_o: float = spec("1 (phase-normalised stiffness)", gt=0.0, le=1e5)
    alpha_x: float = spec("1", gt=0.0, le=50.0)
    n_basis: int = spec("count", ge=2, le=500)
    basis_width: float = spec("1 (std of a basis / spacing of centres)", gt=0.0, le=10.0)
    ridge: float = spec("1 (least-squares regularisation)", ge=0.0)
    switch_min_progress: float = spec("1 (1 - x)", gt=0.0, lt=1.0)


@dataclass(frozen=True)
class ISOSSMConfig:
    """ISO/TS 15066 speed and separation monitoring parameters (see ``hrc_viz.safety``)."""

    v_h: float = spec("m/s", ge=0.0)
    T_r: float = spec("s", ge=0.0)
    T_s: float = spec("s", ge=0.0)
    C: float = spec("m", ge=0.0)
    Z_d: float = spec("m", ge=0.0)
    Z_r: float = spec("m", ge=0.0)


@dataclass(frozen=True)
class SafetyConfig:
    """Speed scaling near the hand (section 3.4)."""

    mode: Literal["paper", "iso_ts_15066"] = spec()
    d_s: float = spec("m", gt=0.0, le=5.0)
    d_u: float = spec("m", ge=0.0, le=5.0)
    delta: float = spec("m", gt=0.0, lt=1e-3)
    iso_ts_15066: ISOSSMConfig = spec()


@dataclass(frozen=True)
class OnsetConfig:
    """Motion onset / cessation detection (section 3.2.1)."""

    debounce_samples: int = spec("samples", ge=1, le=30)
    pre_samples: int = spec("samples", ge=0, le=100)
    post_samples: int = spec("samples", ge=0, le=100)
    rest_lookback: float = spec("s", ge=0.0, le=60.0)


@dataclass(frozen=True)
class RateConfig:
    """A sampling rate."""

    rate_hz: float = spec("Hz", gt=0.0, le=100000.0)


@dataclass(frozen=True)
class IntentTrainConfig:
    """Training of the intention networks (section 4.1.2)."""

    lr: float = spec("1 (Adam learning rate)", gt=0.0, le=1.0)
    lr_transformer: float = spec(
        "1 (Adam learning rate of the transformer and its ablation)", gt=0.0, le=1.0
    )
    batch_size: int = spec("trajectories", ge=1)
    max_epochs: int = spec("epochs", ge=1)
    patience: int = spec("epochs without validation improvement", ge=1)
    gamma_alpha: float = spec("1 (alpha of the prefix weights gamma_n)", ge=0.0, le=100.0)
    prefixes_per_trajectory: int = spec("prefixes sampled per trajectory and step (0: all)", ge=0)
    val_fraction: float = spec("1 (share of TRAIN held out when no --val)", gt=0.0, lt=1.0)
    val_by: Literal["random", "subject"] = spec()
    workplace_shift: float = spec(
        "m (half-width of the random x, y offset given to the world positions of "
        "start-velocity-world inputs in training; 0: none)",
        ge=0.0,
        le=1.0,
    )
    time_warp: float = spec(
        "1 (largest factor by which a training reach is made slower or faster, drawn log-uniform "
        "per trajectory and epoch; 1: none)",
        ge=1.0,
        le=10.0,
    )
    residual_l2: float = spec(
        "1 (weight of the mean squared logit the network adds to the end-point prior, or of its "
        "logits without one, per prefix; 0: none)",
        ge=0.0,
        le=1e4,
    )
    seed: int = spec("seed")
    threads: int = spec("torch threads", ge=1, le=256)
    device: Literal["auto", "cpu", "cuda"] = spec()


@dataclass(frozen=True)
class AdaptConfig:
    """Online adaptation to the worker at hand (``hrc_viz.intent.adapt``): a streaming LSTM's output
    layer, or a fitted rule's end points (:func:`hrc_viz.intent.baselines.adapted`)."""

    enabled: bool = spec()
    steps: int = spec("gradient steps per finished reach", ge=1, le=1000)
    lr: float = spec("1 (step size)", gt=0.0, le=10.0)
    l2: float = spec("1 (pull towards the trained layer)", ge=0.0, le=1e4)
    rule_prior: float = spec(
        "reaches (a fitted rule's trained end point of a slot weighs as much as this many of "
        "the worker's reaches of it; the LSTM's end-point prior's too)",
        ge=0.0,
        le=1e4,
    )
    prior_end_points: bool = spec()


@dataclass(frozen=True)
class IntentModelConfig:
    """Size and regularisation of the networks that new training builds (checkpoints carry their own)."""

    d_model: int = spec(
        "units (width of the features and of every layer; paper: 256)", ge=4, le=4096
    )
    lstm_layers: int = spec("layers (stacked LSTM layers; paper: 3)", ge=1, le=16)
    dropout: float = spec(
        "1 (share of LSTM features dropped while training; 0: none)", ge=0.0, lt=1.0
    )
    end_point_prior: bool = spec()
    heading_prior: bool = spec()
    minimum_jerk_prior: bool = spec()


@dataclass(frozen=True)
class IntentConfig:
    """Intention recognition: the model the app uses and how models are built and trained."""

    model_path: str = spec()
    normalisation: Literal[
        "world",
        "start",
        "both",
        "velocity",
        "start-velocity",
        "start-velocity-world",
        "goals",
        "auto",
    ] = spec()
    prep_mode: PrepMode = spec()
    tf_attention: TfAttention = spec()
    rule_probabilities: bool = spec()
    adapt: AdaptConfig = spec()
    model: IntentModelConfig = spec()
    train: IntentTrainConfig = spec()


@dataclass(frozen=True)
class AppConfig:
    """The web app."""

    host: str = spec()
    port: int = spec("TCP port", ge=1, le=65535)
    lighting: Literal["environment", "plain"] = spec()


@dataclass(frozen=True)
class SyntheticConfig:
    """The synthetic worker (``hrc_viz.data.synthetic``); ``subject_*`` ranges are drawn once per subject."""

    n_recordings: int = spec("count", ge=1, le=100000)
    n_subjects: int = spec("count", ge=1, le=1000)
    subject_duration: Range = spec("s", gt=0.0, le=30.0)
    duration_jitter: float = spec("1 (lognormal sigma)", ge=0.0, le=2.0)
    duration_limits: Range = spec("s", gt=0.0, le=30.0)
    speed_skew: Range = spec("1 (exponent of time; < 1 peaks early)", gt=0.34, le=3.0)
    subject_lift: Range = spec("m", ge=0.0, le=1.0)
    lift_jitter: float = spec("m", ge=0.0, le=1.0)
    subject_bow: Range = spec("m", ge=-1.0, le=1.0)
    bow_jitter: float = spec("m", ge=0.0, le=1.0)
    subject_divergence: Range = spec("1 (fraction of the reach)", ge=0.0, lt=1.0)
    divergence_jitter: float = spec("1", ge=0.0, le=1.0)
    divergence_span: float = spec("1 (fraction of the reach)", gt=0.0, le=1.0)
    subject_start_offset: float = spec("m", ge=0.0, le=1.0)
    # Between-person factors of the diverse population (assets/populations/diverse.yaml); 0 = off,
    # and then the generator draws nothing for them, so the shipped population stays bit for bit.
    subject_end_offset: float = spec("m", ge=0.0, le=1.0)
    subject_swerve: float = spec("m", ge=0.0, le=1.0)
    subject_pause: Range = spec("s", ge=0.0, le=10.0)
    subject_workplace: float = spec("m", ge=0.0, le=1.0)
    start_jitter: float = spec("m", ge=0.0, le=1.0)
    goal_jitter: float = spec("m", ge=0.0, le=1.0)
    fingertip_height: float = spec("m", ge=0.0, le=1.0)
    rest_samples: int = spec("samples", ge=0, le=1000)
    noise_std: float = spec("m", ge=0.0, le=1.0)
    outlier_prob: float = spec("1 (per sample)", ge=0.0, le=1.0)
    outlier_depth: Range = spec("m", ge=0.0, le=5.0)
    dropout_prob: float = spec("1 (per recording)", ge=0.0, le=1.0)
    dropout_length: tuple[int, int] = spec("samples", ge=1, le=1000)
    camera_position: Vec3 = spec("m")

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, tuple) and len(value) == 2 and value[0] > value[1]:
                raise ConfigError(
                    f"synthetic.{f.name} = {list(value)}: the range must be [low, high] with low <= high"
                )


@dataclass(frozen=True)
class AugmentConfig:
    """DMP augmentation of a split (``hrc_viz.data.augment``): target sizes and noise scales."""

    train: int = spec("trajectories", ge=1)
    val: int = spec("trajectories", ge=1)
    test: int = spec("trajectories", ge=1)
    y0_noise: float = spec("1 (x std of the training starts)", ge=0.0, le=10.0)
    g_noise: float = spec("1 (x within-slot std of the training goals)", ge=0.0, le=10.0)
    tau_noise: float = spec("1 (x std of the training log-durations)", ge=0.0, le=10.0)
    noise_std: float = spec("m", ge=0.0, le=1.0)
    smoothing: int = spec("samples (median window before encoding)", ge=1, le=31)
    integration_dt: float = spec("s", gt=0.0, le=0.1)
    shape_mix: float = spec("1 (largest share of another person's path shape)", ge=0.0, le=1.0)


@dataclass(frozen=True)
class SplitsConfig:
    """Random splits of the recordings into train / val / test."""

    n_splits: int = spec("count", ge=1, le=100)
    val_recordings: int = spec("recordings", ge=1)
    test_recordings: int = spec("recordings", ge=1)


@dataclass(frozen=True)
class Config:
    """All tunables of hrc_viz."""

    workcell: WorkcellConfig = spec()
    robot: RobotConfig = spec()
    supervisor: SupervisorConfig = spec()
    dmp: DMPConfig = spec()
    safety: SafetyConfig = spec()
    onset: OnsetConfig = spec()
    camera: RateConfig = spec()
    control: RateConfig = spec()
    intent: IntentConfig = spec()
    app: AppConfig = spec()
    synthetic: SyntheticConfig = spec()
    augment: AugmentConfig = spec()
    splits: SplitsConfig = spec()

    def __post_init__(self) -> None:
        _check_cross_fields(self)


def _check_cross_fields(cfg: Config) -> None:
    if not cfg.safety.d_u < cfg.safety.d_s:
        raise ConfigError(
            f"safety.d_u = {cfg.safety.d_u} must be smaller than safety.d_s = {cfg.safety.d_s}"
        )
    slots = cfg.workcell.slots
    if len(slots) < 2:
        raise ConfigError(f"workcell.slots: need at least 2 slots, got {len(slots)}")
    sp = cfg.splits
    n_rec = cfg.synthetic.n_recordings
    if sp.n_splits * sp.test_recordings > n_rec:
        raise ConfigError(
            f"splits: {sp.n_splits} disjoint test subsets of {sp.test_recordings} recordings need "
            f"{sp.n_splits * sp.test_recordings}, but synthetic.n_recordings = {n_rec}"
        )
    if sp.test_recordings + sp.val_recordings >= n_rec:
        raise ConfigError(
            f"splits: {sp.test_recordings} test plus {sp.val_recordings} validation recordings leave no "
            f"training recordings out of synthetic.n_recordings = {n_rec}"
        )
    lost = cfg.supervisor.lost_tracking
    if not lost.slow_after <= lost.stop_after:
        raise ConfigError(
            f"supervisor.lost_tracking.slow_after = {lost.slow_after} must not exceed stop_after = {lost.stop_after}"
        )
    names = [s.name for s in slots]
    if len(set(names)) != len(names):
        raise ConfigError(f"workcell.slots: slot names must be unique, got {names}")


# --------------------------------------------------------------------------- loading


def load_config(path: str | Path | None = None) -> Config:
    """Load and validate the shipped ``config.yaml``, with the file at ``path`` laid over it.

    A user's file may hold only the keys it changes; a list (the slots) is
    replaced whole.  Errors name the file and the key.
    """
    base = _read_yaml(DEFAULT_PATH)
    if path is not None and Path(path).resolve() != DEFAULT_PATH:
        override = _read_yaml(Path(path))
        try:
            _check_known(Config, override, "")
        except ConfigError as exc:
            raise ConfigError(f"{path}: {exc}") from None
        base = merge(base, override)
    try:
        return from_dict(base)
    except ConfigError as exc:
        raise ConfigError(f"{path or DEFAULT_PATH}: {exc}") from None


@functools.lru_cache(maxsize=1)
def default_config() -> Config:
    """The shipped ``config.yaml``, loaded once (for defaults of library functions)."""
    return load_config()


def _read_yaml(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise ConfigError(f"config file not found: {path}")
    try:
        raw = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML: {exc}") from exc
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise ConfigError(
            f"{path}: the top level must be a mapping of keys, got {type(raw).__name__}"
        )
    return raw


def merge(base: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    """Deep-merge mappings: keys of ``override`` replace or extend those of ``base``."""
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value)
        else:
            out[key] = value
    return out


def from_dict(raw: dict[str, Any]) -> Config:
    """Build a validated :class:`Config` from a complete nested mapping (as YAML gives it)."""
    return _build(Config, raw, "")


def _check_known(cls: type, raw: Any, prefix: str) -> None:
    """Fail on keys that ``cls`` does not know, before a partial file is merged."""
    if not isinstance(raw, dict):
        return
    fields = {f.name: f for f in dataclasses.fields(cls)}
    hints = typing.get_type_hints(cls)
    for name, value in raw.items():
        if name not in fields:
            where = prefix.rstrip(".") or "the top level"
            raise ConfigError(
                f"unknown key {prefix}{name!s}; allowed under {where}: {', '.join(fields)}"
            )
        if dataclasses.is_dataclass(hints[name]):
            _check_known(hints[name], value, f"{prefix}{name}.")


def _build(cls: type, raw: Any, prefix: str) -> Any:
    where = prefix.rstrip(".") or "the top level"
    if not isinstance(raw, dict):
        raise ConfigError(f"{where} must be a mapping of keys, got {type(raw).__name__} {raw!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    _check_known(cls, raw, prefix)
    missing = [name for name in fields if name not in raw]
    if missing:
        raise ConfigError(f"missing key {prefix}{missing[0]} under {where}")
    values = {}
    for name, value in raw.items():
        f = fields[name]
        values[name] = _convert(hints[name], value, f"{prefix}{name}", f.metadata)
    try:
        return cls(**values)
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where}: {exc}") from None


def _convert(tp: Any, value: Any, key: str, meta: Any) -> Any:
    origin = typing.get_origin(tp)
    unit = f" ({meta.get('unit')})" if meta and meta.get("unit") else ""
    if dataclasses.is_dataclass(tp):
        return _build(tp, value, key + ".")
    if origin is Literal:
        choices = typing.get_args(tp)
        if value not in choices:
            raise ConfigError(f"{key} = {value!r}: must be one of {', '.join(map(repr, choices))}")
        return value
    if origin is list:
        (item_tp,) = typing.get_args(tp)
        if not isinstance(value, list):
            raise ConfigError(f"{key} = {value!r}: must be a list")
        return [_convert(item_tp, v, f"{key}[{i}]", meta) for i, v in enumerate(value)]
    if origin is tuple:
        item_tps = typing.get_args(tp)
        if not isinstance(value, (list, tuple)) or len(value) != len(item_tps):
            raise ConfigError(f"{key} = {value!r}: must be a list of {len(item_tps)} numbers{unit}")
        return tuple(
            _convert(t, v, f"{key}[{i}]", meta) for i, (t, v) in enumerate(zip(item_tps, value))
        )
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key} = {value!r}: must be true or false")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key} = {value!r}: must be a string")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key} = {value!r}: must be an integer{unit}")
        _check_range(key, value, meta, unit)
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key} = {value!r}: must be a number{unit}{_yaml_text_hint(value)}")
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f"{key} = {value!r}: must be finite{unit}")
        _check_range(key, value, meta, unit)
        return value
    raise TypeError(f"{key}: unsupported field type {tp!r}")


def _yaml_text_hint(value: Any) -> str:
    """Why YAML read a number as text: ``1.0e9`` and ``1e9`` need a signed exponent (``1.0e+9``)."""
    if not isinstance(value, str):
        return ""
    try:
        number = float(value)
    except ValueError:
        return ""
    if "e" not in value.lower():
        return ""
    mantissa, exponent = value.lower().split("e", 1)
    if "." not in mantissa:
        mantissa += ".0"
    if exponent[:1] not in "+-":
        exponent = "+" + exponent
    return f"; YAML reads {value} as text, write {mantissa}e{exponent} (= {number:g})"


def _check_range(key: str, value: float, meta: Any, unit: str) -> None:
    if not meta:
        return
    checks = [
        ("gt", lambda b: value > b, "> {}"),
        ("ge", lambda b: value >= b, ">= {}"),
        ("lt", lambda b: value < b, "< {}"),
        ("le", lambda b: value <= b, "<= {}"),
    ]
    allowed = [fmt.format(meta[k]) for k, _, fmt in checks if meta.get(k) is not None]
    for k, ok, _ in checks:
        if meta.get(k) is not None and not ok(meta[k]):
            raise ConfigError(f"{key} = {value!r}{unit}: allowed is {' and '.join(allowed)}")
