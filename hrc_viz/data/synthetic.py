"""Synthetic worker: index-fingertip reaches from the start area to the slots, with subjects and sensor effects.

The paper's 215 recordings are not public; this generator makes recordings of
the same structure (section 4.1.1, Figure 4).  One reach of subject ``s`` to
slot ``k`` (every number from ``config.yaml``'s ``synthetic`` section):

* **Timing.**  Duration ``T = clip(T_s exp(N(0, duration_jitter)), duration_limits)``;
  progress ``m(t) = minimum_jerk((t/T)^p)`` with a skew ``p < 1`` that puts the
  peak speed a little early, as in human reaches.
* **Coarse to fine.**  The hand aims at the casting model as a whole first: its
  aim point moves from the model's centre to the slot as
  ``w = minimum_jerk((t/T - s0)/(s1 - s0))`` (clipped to [0, 1]), from the
  subject's divergence fraction ``s0`` to ``s1 = s0 + divergence_span``.  Position: ``c = start + m (aim - start)``.
* **Curvature and height.**  A sideways bow ``b sin(pi m)`` in the xy-plane
  (perpendicular to the start -> model direction, i.e. along the row of slots,
  which is what makes early reaches ambiguous) and a lift ``h sin(pi m)`` in z.
  ``b`` and ``h`` scatter around the subject's values.
* **Rest.**  ``rest_samples`` still samples at each end.
* **Sensor** (MediaPipe fingertip + depth): Gaussian noise per axis, depth
  outliers along the camera ray (the depth pixel hits the table behind the
  finger), and at most one short dropout (NaN samples) per recording.

Subjects differ in mean duration (speed), bow (curvature), lift (height),
divergence fraction and habitual start point.  Three more between-person
factors are off in the shipped population and on in the diverse one
(``assets/populations/diverse.yaml``, whose figures are in the README):

* **End offset.**  Where the fingertip ends over a slot, a per-subject
  offset (people hold a ring differently); z is scaled by 0.3.
* **Swerve.**  An S-shaped sideways component ``w sin(2 pi m)``, per subject.
* **Workplace** (``subject_workplace``, off in both shipped populations).  The
  whole reach of a subject, start and slots alike, moved by one offset in
  x and y: a person who sits elsewhere relative to the camera, or lays out
  their targets around where they sit.  Drawn from its own seeded stream,
  so the rest of a population is the same with it as without it.
* **Hesitation.**  A slow-down of ``pause`` seconds in all (the speed dips to a tenth and
  recovers, on a ``sin^2`` window) that begins at the subject's fraction
  ``pause_at`` of the motion; the reach lasts ``T + pause``.

A factor set to 0 draws no random numbers, so the shipped population is
the same bit for bit as before these factors existed.  All randomness comes from one
``numpy.random.Generator`` seeded by the caller: the same seed gives the same
recordings, bit for bit.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from hrc_viz.config import SyntheticConfig
from hrc_viz.data.format import Dataset, from_trajectories
from hrc_viz.safety import minimum_jerk
from hrc_viz.workcell import Workcell


@dataclass(frozen=True)
class Subject:
    """A virtual worker's habits."""

    duration: float  # s, mean reach duration
    lift: float  # m
    bow: float  # m
    divergence: float  # 1, fraction of the reach
    start_offset: np.ndarray  # (3,) m, habitual start point relative to the start area's centre
    end_offset: np.ndarray = dataclasses.field(
        default_factory=lambda: np.zeros(3)
    )  # (3,) m, at the slot
    swerve: float = 0.0  # m, amplitude of the sideways sin(2 pi m) component
    pause: float = 0.0  # s, extra time of the mid-reach hesitation
    pause_at: float = 0.0  # 1, fraction of the motion where the hesitation begins


def draw_subjects(cfg: SyntheticConfig, rng: np.random.Generator) -> list[Subject]:
    """Draw ``cfg.n_subjects`` subjects uniformly from the configured ranges."""
    subjects = []
    for _ in range(cfg.n_subjects):
        offset = rng.uniform(-cfg.subject_start_offset, cfg.subject_start_offset, 3) * np.array(
            [1.0, 1.0, 0.3]
        )
        person = Subject(
            duration=rng.uniform(*cfg.subject_duration),
            lift=rng.uniform(*cfg.subject_lift),
            bow=rng.uniform(*cfg.subject_bow),
            divergence=rng.uniform(*cfg.subject_divergence),
            start_offset=offset,
        )
        # The diverse population's factors: drawn only where set, so the shipped draws do not move.
        if cfg.subject_end_offset > 0:
            end = rng.uniform(-cfg.subject_end_offset, cfg.subject_end_offset, 3)
            person = dataclasses.replace(person, end_offset=end * np.array([1.0, 1.0, 0.3]))
        if cfg.subject_swerve > 0:
            person = dataclasses.replace(
                person, swerve=rng.uniform(-cfg.subject_swerve, cfg.subject_swerve)
            )
        if cfg.subject_pause[1] > 0:
            pause, at = rng.uniform(*cfg.subject_pause), rng.uniform(0.2, 0.5)
            person = dataclasses.replace(person, pause=pause, pause_at=at)
        subjects.append(person)
    return subjects


def clean_reach(
    cell: Workcell,
    cfg: SyntheticConfig,
    subject: Subject,
    slot: int,
    rate_hz: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """One noise-free fingertip reach ``(n, 3)`` of ``subject`` to ``slot``, rest samples included."""
    duration = float(
        np.clip(
            subject.duration * np.exp(rng.normal(0.0, cfg.duration_jitter)), *cfg.duration_limits
        )
    )
    skew = rng.uniform(*cfg.speed_skew)
    n = max(int(round((duration + subject.pause) * rate_hz)) + 1, 3)
    s = _motion_time(n, duration, subject.pause, subject.pause_at)
    progress = minimum_jerk(s**skew)

    lift_up = np.array([0.0, 0.0, cfg.fingertip_height])
    start = (
        cell.start_area.center
        + subject.start_offset
        + rng.uniform(-cfg.start_jitter, cfg.start_jitter, 3) * np.array([1.0, 1.0, 0.3])
    )
    centre = cell.slot_positions.mean(axis=0) + lift_up
    goal = (
        cell.slot_positions[slot]
        + lift_up
        + subject.end_offset
        + rng.normal(0.0, cfg.goal_jitter, 3)
    )

    s0 = float(np.clip(subject.divergence + rng.normal(0.0, cfg.divergence_jitter), 0.0, 0.95))
    s1 = min(s0 + cfg.divergence_span, 1.0)
    blend = minimum_jerk(np.clip((s - s0) / (s1 - s0), 0.0, 1.0))
    aim = centre + blend[:, None] * (goal - centre)
    path = start + progress[:, None] * (aim - start)

    heading = (centre - start)[:2]
    sideways = np.array([-heading[1], heading[0], 0.0]) / np.linalg.norm(heading)
    bow = subject.bow + rng.normal(0.0, cfg.bow_jitter)
    lift = max(subject.lift + rng.normal(0.0, cfg.lift_jitter), 0.0)
    arc = np.sin(np.pi * progress)[:, None]
    path = path + arc * (bow * sideways + lift * np.array([0.0, 0.0, 1.0]))
    if subject.swerve:
        path = path + (subject.swerve * np.sin(2.0 * np.pi * progress))[:, None] * sideways

    rest = cfg.rest_samples
    return np.concatenate([np.repeat(path[:1], rest, 0), path, np.repeat(path[-1:], rest, 0)])


def _motion_time(n: int, duration: float, pause: float, pause_at: float) -> np.ndarray:
    """Normalised motion time ``s`` (0 .. 1) at ``n`` equally spaced samples of a reach of ``duration + pause`` s.

    Without a pause, ``s`` is linear.  With one, the motion's speed dips to a tenth on a
    ``sin^2`` window of width ``pause / 0.45`` s that begins at ``pause_at`` of the motion, which
    costs exactly ``pause`` seconds where the window fits in the reach (and ``s`` still ends at 1).
    """
    if pause <= 0:
        return np.linspace(0.0, 1.0, n)
    t = np.linspace(0.0, duration + pause, n)
    width = pause / 0.45
    u = np.clip((t - pause_at * duration) / width, 0.0, 1.0)
    speed = 1.0 - 0.9 * np.sin(np.pi * u) ** 2
    tau = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(t))])
    return tau / tau[-1]


def sensor_effects(
    clean: np.ndarray,
    cfg: SyntheticConfig,
    rng: np.random.Generator,
    noise_std: float | None = None,
) -> np.ndarray:
    """What the camera pipeline reports for a true fingertip path ``(n, 3)``: noise, depth outliers, a dropout."""
    noisy = clean + rng.normal(0.0, cfg.noise_std if noise_std is None else noise_std, clean.shape)
    rays = clean - np.asarray(cfg.camera_position)
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    outliers = rng.random(len(clean)) < cfg.outlier_prob
    noisy[outliers] += rays[outliers] * rng.uniform(*cfg.outlier_depth, (int(outliers.sum()), 1))
    if rng.random() < cfg.dropout_prob and len(clean) > 6:
        length = int(rng.integers(cfg.dropout_length[0], cfg.dropout_length[1] + 1))
        length = min(length, len(clean) - 4)
        first = int(rng.integers(2, len(clean) - length - 1))
        noisy[first : first + length] = np.nan
    return noisy


def generate_recordings(cell: Workcell, cfg: SyntheticConfig, rate_hz: float, seed: int) -> Dataset:
    """``cfg.n_recordings`` labelled recordings, balanced over slots, spread over the subjects.

    ``recording_id`` is ``0 .. M-1``; ``subject`` says who performed each.
    """
    rng = np.random.default_rng(seed)
    subjects = draw_subjects(cfg, rng)
    m = cfg.n_recordings
    labels = rng.permutation(np.arange(m) % cell.n_slots)
    who = rng.permutation(np.arange(m) % cfg.n_subjects)
    place = np.zeros((cfg.n_subjects, 3))
    if cfg.subject_workplace > 0:  # its own stream: every other draw stays where it was
        w = cfg.subject_workplace
        place[:, :2] = np.random.default_rng([seed, 0x3E]).uniform(-w, w, (cfg.n_subjects, 2))
    trajectories = [
        sensor_effects(
            clean_reach(cell, cfg, subjects[who[j]], int(labels[j]), rate_hz, rng) + place[who[j]],
            cfg,
            rng,
        )
        for j in range(m)
    ]
    return from_trajectories(
        trajectories,
        labels,
        list(cell.slot_names),
        rate_hz,
        subject=who,
        recording_id=np.arange(m),
        augmented=np.zeros(m, bool),
    )


def scripted_reaches(
    cell: Workcell,
    cfg: SyntheticConfig,
    slots: list[int],
    rate_hz: float,
    subject: int = 0,
    speed: float = 1.0,
    seed: int = 0,
) -> Dataset:
    """Clean reaches of one synthetic ``subject`` to ``slots`` in turn, ``speed`` times its own pace.

    For the web app's "send the hand to a slot": the same motion model as the
    recordings (no sensor noise), one trajectory per slot, to be strung into a
    worker's day by :class:`~hrc_viz.sources.WorkerReplay`.  The subjects are
    those of ``draw_subjects`` with the generator's seed, so subject ``k`` is
    always the same person.
    """
    if not slots:
        raise ValueError("scripted_reaches needs at least one slot")
    for slot in slots:
        if not 0 <= slot < cell.n_slots:
            raise ValueError(f"slot {slot + 1} out of range 1..{cell.n_slots}")
    if not 0.1 <= speed <= 10.0:
        raise ValueError(f"speed must be within 0.1..10, got {speed}")
    subjects = draw_subjects(cfg, np.random.default_rng(seed))
    if not 0 <= subject < len(subjects):
        raise ValueError(f"subject {subject} out of range 0..{len(subjects) - 1}")
    person = dataclasses.replace(subjects[subject], duration=subjects[subject].duration / speed)
    limits = (cfg.duration_limits[0] / speed, cfg.duration_limits[1] / speed)
    fast = dataclasses.replace(cfg, duration_limits=limits)
    rng = np.random.default_rng(seed + 1)
    reaches = [clean_reach(cell, fast, person, slot, rate_hz, rng) for slot in slots]
    names = [f"slot_{k + 1}" for k in range(cell.n_slots)]
    return from_trajectories(reaches, slots, names, rate_hz)
