"""Prefix training of the intention networks (sections 3.2 and 4.1.2).

Loss of one trajectory of L samples: ``(1/L) sum_n gamma_n CE(p_n, k)`` over its
prefixes n = 1..L, with ``gamma_n`` the logistic weights of
:func:`hrc_viz.intent.inputs.gamma`; the batch loss is the mean over its
trajectories.  Adam (lr 1e-3), batches of 40 trajectories, early stopping
after ``patience`` epochs without a lower validation loss, best weights kept.

How the prefix outputs are computed (:mod:`hrc_viz.intent.prefixes`):

* where one pass gives every prefix exactly (LSTM with causal or no
  preprocessing; transformer with causal preprocessing and causal attention),
  every prefix of every trajectory enters every step;
* elsewhere (the paper's centred preprocessing, full attention, P&F) each
  step draws ``prefixes_per_trajectory`` prefix lengths per trajectory with
  probability ``gamma_n / sum(gamma)`` and weighs their mean loss by
  ``sum(gamma) / L``: an unbiased estimate of the full loss above, with each
  drawn prefix computed exactly as if run on its own.

Validation loss and accuracy use the prefixes at 10 %, 20 %, ..., 100 % of
each validation trajectory, computed exactly.

With the end-point prior (``intent.model.end_point_prior``, LSTM networks on
``velocity``, ``start-velocity(-world)`` or ``goals`` inputs; see ``models.EndPointPrior``)
the class end points come from the training set (in the inputs' frame: world
positions, or displacements from the reach's start for ``start-velocity(-world)``),
the prior's gain and radius are fitted to the training prefixes first (:func:`fit_prior`), and the model before any
epoch, which is the end-point rule alone, is validated as "epoch 0": if no
epoch does better on the held-out people, that is the model kept.  With
``intent.model.heading_prior`` as well (displacement inputs only) the prior
carries the heading rule's term too, fitted after the end-point term's
(:func:`fit_prior`), and epoch 0 is the two rules together.

With ``intent.train.workplace_shift`` above 0 (the default is 0), on
``start-velocity-world`` inputs (what ``normalisation: auto`` takes where it
cannot show that world positions carry over from one person to another) each
training trajectory's world positions are moved by an offset of its own, drawn
again every epoch, uniform within that many metres in x and y
(:func:`shift_world`); validation reaches of the training people are moved
once.  The network then reads where the hand is in the frame only as coarsely
as a new person's place may differ; the prior, on displacements, is untouched
(README, "How far away the new person works": it pays only where the new
person works further away than anyone recorded, so it is off by default).

With ``intent.train.time_warp`` above 1, each training reach is replayed slower
or faster every epoch (:func:`warp_time`: resampled to ``r`` times its length,
``r`` log-uniform in ``[1/w, w]``, a new ``r`` per trajectory and epoch) before
it is normalised; validation reaches stay as recorded.  A network trained on
one person's pace then meets another's (README, "How fast the new person
moves").

With ``intent.train.residual_l2`` above 0, each prefix's cross-entropy gets that
weight times the mean square of what the network adds to the end-point prior
(:func:`residual_square`), weighted as the cross-entropy; validation, which
chooses the epoch, stays the cross-entropy alone (README, "Holding the network
near the rule": it pays on one proxy and costs on another, so it is off).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict

import numpy as np
import torch
from tqdm import tqdm

from hrc_viz.config import IntentConfig
from hrc_viz.data.format import FRACTIONS, Dataset, no_training_trajectory, prefix_length
from hrc_viz.data.trim import start_record
from hrc_viz.intent import baselines, checkpoint, inputs
from hrc_viz.intent.inputs import Normalizer, forward_fill, gamma
from hrc_viz.intent.models import EndPointPrior, ModelConfig, build_model, rows_context
from hrc_viz.intent.prefixes import pad, prefix_logits


def hold_out(
    ds: Dataset, fraction: float, seed: int, by: str = "random"
) -> tuple[Dataset, Dataset]:
    """A seeded share of ``ds`` as validation; the rest for training.

    ``by="subject"`` holds out whole people (every recording of a subject, and
    every augmented copy of one, goes to one side), so early stopping asks how
    well the model does on people it has not trained on; it falls back to
    ``random`` where ``ds`` names fewer than 3 subjects.  ``"random"`` is a
    share of each label's trajectories.
    """
    if by == "subject" and ds.subject is not None and len(np.unique(ds.subject)) >= 3:
        return _hold_out_subjects(ds, fraction, seed)
    rng = np.random.default_rng([seed, 0xA1])
    val = []
    for k in range(ds.n_classes):
        members = np.flatnonzero(ds.labels == k)
        n_val = int(round(fraction * len(members)))
        val.extend(rng.permutation(members)[:n_val].tolist())
    val = np.sort(np.array(val, dtype=int))
    train = np.setdiff1d(np.arange(len(ds)), val)
    if len(val) == 0 or len(train) == 0:
        counts = np.bincount(ds.labels, minlength=ds.n_classes)
        if len(val) == 0 and counts.max() >= 2:
            # round(f * n) >= 1 for the largest class: f * n above 0.5 (0.5 rounds to 0)
            needed = math.floor(50.0 / counts.max()) / 100 + 0.01
            advice = (
                f": {fraction:.0%} of each class's {counts.min()}-{counts.max()} rounds to none. "
                "Give a validation file (--val VAL.npz, e.g. a few reaches of another person), or "
                f"hold out a larger share: intent.train.val_fraction of at least {needed:.2f} in "
                "a --config YAML"
            )
        else:
            advice = ": each class needs 2 trajectories or more (or give --val VAL.npz)"
        raise ValueError(
            f"cannot hold out {fraction:.0%} of {len(ds)} trajectories for validation{advice}"
        )
    return ds.subset(train), ds.subset(val)


def held_out_what(val_ds: Dataset, by: str, named: int) -> str:
    """What :func:`hold_out` kept for validation, in words (``named``: subjects TRAIN named)."""
    if by == "subject" and named >= 3:
        people = ", ".join(str(int(s)) for s in np.unique(val_ds.subject))
        return f"{len(val_ds)} trajectories of held-out people (subject {people})"
    why = {
        0: "TRAIN names no subject; a CSV names them in a subject column",
        1: "TRAIN names 1 subject; whole people are held out from 3 on",
        2: "TRAIN names 2 subjects; whole people are held out from 3 on",
    }
    reason = "val_by: random" if by != "subject" else why[named]
    return f"a random {len(val_ds)} trajectories ({reason})"


def hold_out_and_say(ds: Dataset, tcfg) -> tuple[Dataset, Dataset]:
    """:func:`hold_out` by ``tcfg``'s rule (``intent.train``), printing what it kept for early stopping."""
    named = 0 if ds.subject is None else len(np.unique(ds.subject))
    train, val = hold_out(ds, tcfg.val_fraction, tcfg.seed, tcfg.val_by)
    print(f"early stopping on {held_out_what(val, tcfg.val_by, named)}")
    return train, val


def _hold_out_subjects(ds: Dataset, fraction: float, seed: int) -> tuple[Dataset, Dataset]:
    """Whole subjects, in a seeded order, until at least ``fraction`` of the trajectories (never all but one)."""
    rng = np.random.default_rng([seed, 0x5B])
    subjects = rng.permutation(np.unique(ds.subject))
    chosen, count = [], 0
    for s in subjects[:-2]:  # at least two subjects stay for training
        if count >= fraction * len(ds):
            break
        chosen.append(s)
        count += int(np.sum(ds.subject == s))
    val = np.flatnonzero(np.isin(ds.subject, chosen))
    train = np.setdiff1d(np.arange(len(ds)), val)
    return ds.subset(train), ds.subset(val)


def resolve_device(name: str) -> torch.device:
    """The torch device for ``auto`` (CUDA where torch sees a GPU, else CPU), ``cpu`` or ``cuda``."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        build = torch.version.cuda and f"CUDA {torch.version.cuda} build" or "CPU-only build"
        raise ValueError(
            f"--device cuda: torch {torch.__version__} ({build}) sees no CUDA GPU; "
            "install the CUDA build of the same torch version (README: Training on a GPU) "
            "or use --device cpu / auto"
        )
    if name not in ("cpu", "cuda"):
        raise ValueError(f"unknown device {name!r}: expected auto, cpu or cuda")
    return torch.device(name)


def _inputs(
    ds: Dataset, normalizer: Normalizer, device: torch.device
) -> tuple[list[torch.Tensor], list[int], np.ndarray]:
    """Inputs on ``device``, leading missing counts and labels (a trajectory with no valid sample is refused)."""
    xs, leads = [], []
    for j, traj in enumerate(ds.trajectories()):
        x, lead = normalizer.prepare(traj)
        if len(x) == 0:
            raise ValueError(f"trajectory {j} has no valid sample")
        xs.append(torch.as_tensor(x, device=device))
        leads.append(lead)
    return xs, leads, ds.labels


def residual_square(model, logits: torch.Tensor, rows: torch.Tensor) -> torch.Tensor:
    """Per prefix, the mean square of what the network adds to the end-point prior's logits.

    ``logits`` ``(..., m)`` are the model's for prefixes whose last input rows are ``rows``
    ``(..., C)``; without a prior the network's logits are all its own.  Centred over the
    classes, since adding a constant to every logit changes no probability.
    """
    prior = getattr(model, "prior", None)
    own = logits if prior is None else logits - prior(rows)
    own = own - own.mean(dim=-1, keepdim=True)
    return own.pow(2).mean(dim=-1)


def batch_loss(
    model,
    cfg: ModelConfig,
    xs,
    labels,
    alpha: float,
    k: int,
    rng: np.random.Generator,
    residual_l2: float = 0.0,
) -> torch.Tensor:
    """The gamma-weighted prefix loss of a batch of trajectories (see the module docstring).

    With ``residual_l2 > 0`` each prefix's cross-entropy gets ``residual_l2`` times
    :func:`residual_square` added, weighted as it is: a pull of the network towards
    its end-point prior (``intent.train.residual_l2``).
    """
    device = xs[0].device
    if cfg.one_pass_prefixes:
        x, lengths = pad(xs)
        logits = (
            model(x) if cfg.arch.startswith("lstm") else model.forward_all(x, lengths)
        )  # (B, T, m): row n-1 is prefix n
        losses = []
        for b, L in enumerate(lengths.tolist()):
            ce = torch.nn.functional.cross_entropy(
                logits[b, :L], torch.full((L,), int(labels[b]), device=device), reduction="none"
            )
            if residual_l2 > 0:
                ce = ce + residual_l2 * residual_square(model, logits[b, :L], xs[b])
            w = torch.as_tensor(gamma(L, alpha), dtype=torch.float32, device=device)
            losses.append((w * ce).sum() / L)
        return torch.stack(losses).mean()
    pairs, weights, targets = [], [], []
    for b, x in enumerate(xs):
        L = len(x)
        g = gamma(L, alpha)
        draws = (
            np.arange(1, L + 1)
            if k == 0
            else rng.choice(np.arange(1, L + 1), size=k, p=g / g.sum())
        )
        scale = g.sum() / L
        for n in draws:
            pairs.append((b, int(n)))
            weights.append((g[n - 1] / L) if k == 0 else scale / len(draws))
            targets.append(int(labels[b]))
    logits = prefix_logits(model, xs, pairs)
    ce = torch.nn.functional.cross_entropy(
        logits, torch.tensor(targets, device=device), reduction="none"
    )
    if residual_l2 > 0:
        rows = torch.stack([xs[b][n - 1] for b, n in pairs])
        ce = ce + residual_l2 * residual_square(model, logits, rows)
    return (torch.tensor(weights, dtype=torch.float32, device=device) * ce).sum() / len(xs)


@torch.no_grad()
def fraction_logits(
    model, xs: list[torch.Tensor], leads: list[int], chunk: int = 32
) -> torch.Tensor:
    """Logits ``(M, 10, m)`` at 10 %, 20 %, ..., 100 % of each trajectory (in raw samples; leads skipped)."""
    out = []
    for lo in range(0, len(xs), chunk):
        part = xs[lo : lo + chunk]
        pairs, slots = [], []
        for b, x in enumerate(part):
            L = len(x) + leads[lo + b]
            for i, f in enumerate(FRACTIONS):
                n = prefix_length(L, f) - leads[lo + b]
                slots.append((b, i, n))
                if n >= 1:
                    pairs.append((b, n))
        logits = prefix_logits(model, part, pairs) if pairs else None
        res = torch.zeros(len(part), len(FRACTIONS), model.cfg.n_classes, device=part[0].device)
        j = 0
        for b, i, n in slots:
            if n >= 1:
                res[b, i] = logits[j]
                j += 1
        out.append(res)
    return torch.cat(out)


def validate(model, cfg: ModelConfig, xs, leads, labels, alpha: float) -> tuple[float, np.ndarray]:
    """Validation loss (gamma-weighted CE at the 10 fractions) and accuracy at each fraction."""
    model.eval()
    logits = fraction_logits(model, xs, leads)
    model.train()
    device = logits.device
    target = torch.as_tensor(labels, device=device)[:, None].expand(-1, len(FRACTIONS))
    ce = torch.nn.functional.cross_entropy(
        logits.reshape(-1, cfg.n_classes), target.reshape(-1), reduction="none"
    )
    w = torch.as_tensor(gamma(len(FRACTIONS), alpha), dtype=torch.float32, device=device)
    loss = float((ce.view(-1, len(FRACTIONS)) * w).mean())
    acc = (logits.argmax(dim=2) == target).float().mean(dim=0).cpu().numpy()
    return loss, acc


# rows that carry position and velocity first
PRIOR_INPUTS = ("velocity", "start-velocity", "start-velocity-world", "goals")


def class_end_points(ds: Dataset, relative: bool = False) -> np.ndarray:
    """``(m, 3)``: each class's mean last valid sample (the end-point baseline's end points); ``relative``:
    less the reach's first valid sample (mean displacements, the prior's frame on ``start-velocity(-world)`` inputs)."""
    filled = [forward_fill(t)[0] for t in ds.trajectories()]
    if relative:
        filled = [f - f[0] if len(f) else f for f in filled]
    missing = [
        c
        for c in range(ds.n_classes)
        if not any(len(f) for f, k in zip(filled, ds.labels) if k == c)
    ]
    if missing:
        raise ValueError(no_training_trajectory(ds, missing[0]))
    return inputs.class_end_points(filled, ds.labels, ds.n_classes)


def _prior_weights(
    xs: list[torch.Tensor], labels, alpha: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """Targets and weights over every prefix of every trajectory: the loss of the module docstring."""
    device = xs[0].device
    target = torch.cat([torch.full((len(t),), int(k), device=device) for t, k in zip(xs, labels)])
    return target, torch.cat(
        [torch.as_tensor(gamma(len(t), alpha) / len(t), dtype=torch.float32, device=device)
         for t in xs]
    ) / len(xs)  # fmt: skip


@torch.no_grad()
def prior_loss(prior: EndPointPrior, xs: list[torch.Tensor], labels, alpha: float) -> float:
    """The loss of the prior alone, at its gain and radius, over every prefix of every trajectory."""
    target, weight = _prior_weights(xs, labels, alpha)
    ce = torch.nn.functional.cross_entropy(
        prior(torch.cat(xs), *rows_context(xs)), target, reduction="none"
    )
    return float((weight * ce).sum())


RADII = np.geomspace(0.005, 0.64, 15)  # m, the end-point term's radius grid
GAINS = np.geomspace(0.05, 200.0, 49)  # 1, its gain grid
# the heading term's: radii up to well beyond a reach (where the term is linear in D), so gains
# up to 5000 give slopes up to ~1000 per metre
HEADING_RADII = np.geomspace(0.005, 5.12, 11)  # m
HEADING_GAINS = np.geomspace(0.05, 5000.0, 51)  # 1


def _grid(make, target, weight, radii, gains) -> tuple[float, float, float]:
    """``(loss, gain, radius)`` minimising the weighted cross-entropy of ``gain * make(radius)`` (+ its offset)."""
    best = (math.inf, 0.0, 0.0)
    for radius in radii:
        part, offset = make(float(radius))
        for gain in gains:
            ce = torch.nn.functional.cross_entropy(
                offset + float(gain) * part, target, reduction="none"
            )
            loss = float((weight * ce).sum())
            if loss < best[0]:
                best = (loss, float(gain), float(radius))
    return best


@torch.no_grad()
def fit_prior(prior: EndPointPrior, xs: list[torch.Tensor], labels, alpha: float) -> float:
    """Set the prior's gain and radius to those of a grid that minimise the training loss of the prior alone.

    The loss is :func:`prior_loss`; returns its value at the chosen pair.  With the heading
    term, its gain and radius are fitted on a grid of their own with the end-point term as
    it stands, then the end-point term again with the heading term's, then the heading term
    again: each round can only lower the loss.
    """
    target, weight = _prior_weights(xs, labels, alpha)
    x = torch.cat(xs)
    d = prior.distances(x, *rows_context(xs))
    near = d.min(dim=1, keepdim=True).values
    heading = torch.zeros_like(d)  # the heading term's logits as fitted so far (none yet)

    def end_point(radius):  # the end-point term's part, offset by the heading term at call time
        return -(d - near) / (near + radius), heading

    loss, gain, radius = _grid(end_point, target, weight, RADII, GAINS)
    if prior.heading:
        along, far = prior.cosines(x)
        for last in (False, True):
            rule = -gain * (d - near) / (near + radius)
            loss, h_gain, h_radius = _grid(
                lambda r, rule=rule: (along / (far + r), rule),
                target,
                weight,
                HEADING_RADII,
                HEADING_GAINS,
            )
            heading = h_gain * along / (far + h_radius)
            if not last:
                loss, gain, radius = _grid(end_point, target, weight, RADII, GAINS)
        prior.log_heading_gain.fill_(math.log(h_gain))
        prior.log_heading_radius.fill_(math.log(h_radius))
    prior.log_gain.fill_(math.log(gain))
    prior.log_radius.fill_(math.log(radius))
    return loss


# what normalisation auto chooses between: the end-point prior in world coordinates, or on
# displacements (the network then sees both frames)
FRAMES = ("velocity", "start-velocity-world")
# Where TRAIN names no people, world coordinates must beat displacements by this share of the
# displacement rule's loss on the random share held out (README, Several people, no names: on
# such shares one person's recordings differed by -6 to +6 %, several unnamed people's by 24-31 %).
WORLD_MARGIN = 0.15


def rule_losses(
    fit_ds: Dataset, test_ds: Dataset, alpha: float, device: torch.device
) -> dict[str, float]:
    """The end-point rule's loss (:func:`prior_loss`) on ``test_ds`` in each of :data:`FRAMES`,
    fitted on ``fit_ds``."""
    lead = baselines.horizon_samples(fit_ds.rate_hz)
    losses = {}
    for mode in FRAMES:
        norm = Normalizer.fit(fit_ds.trajectories(), mode)
        with torch.device("cpu"):  # made on the CPU and moved, as the networks are
            prior = EndPointPrior(ModelConfig(n_classes=fit_ds.n_classes, input_dim=6))
        prior = prior.to(device)
        ends = class_end_points(fit_ds, relative=norm.relative)
        prior.set_geometry(ends, norm.mean, norm.std, lead)
        xs, _, labels = _inputs(fit_ds, norm, device)
        fit_prior(prior, xs, labels, alpha)
        vxs, _, vlabels = _inputs(test_ds, norm, device)
        losses[mode] = round(prior_loss(prior, vxs, vlabels, alpha), 4)
    return losses


def shift_world(
    xs: list[torch.Tensor], normalizer: Normalizer, half_width: float, rng: np.random.Generator
) -> list[torch.Tensor]:
    """``xs`` with each trajectory's world positions (the channels :attr:`Normalizer.shiftable`)
    moved by an offset of its own, uniform in ``[-half_width, half_width]`` metres in x and in y
    (z kept): the same reach, made by someone who works elsewhere on the table.  Displacements
    and velocity, which the end-point prior reads, do not change."""
    c = normalizer.shiftable
    std = np.asarray(normalizer.std[c : c + 2], dtype=np.float64)
    out = []
    for x in xs:
        d = np.zeros(x.shape[1])
        d[c : c + 2] = rng.uniform(-half_width, half_width, 2) / std
        out.append(x + torch.as_tensor(d, dtype=x.dtype, device=x.device))
    return out


def warp_time(
    filled: list[np.ndarray], factor: float, rng: np.random.Generator
) -> list[np.ndarray]:
    """Each forward-filled reach ``(n, 3)`` replayed slower or faster: resampled, by linear
    interpolation at the same rate, to ``round(n * r)`` samples (at least 2) with ``r`` drawn
    log-uniform in ``[1 / factor, factor]``, one per reach.  Start, end and path stay; the time
    fractions of the reach (where the prefixes are scored) map onto themselves, so the label and
    what "40 % of the reach" means do not change: the same reach, made by someone faster or
    slower.  A reach of fewer than 2 samples is returned as it is."""
    if factor < 1.0:
        raise ValueError(f"time warp factor must be at least 1 (1: none), got {factor}")
    out = []
    for f in filled:
        n = len(f)
        r = float(np.exp(rng.uniform(-math.log(factor), math.log(factor))))
        if n < 2:
            out.append(f)
            continue
        t = np.linspace(0.0, n - 1.0, max(2, int(round(n * r))))
        out.append(np.stack([np.interp(t, np.arange(n), f[:, a]) for a in range(3)], axis=1))
    return out


def workplace_shift(
    metres: float, normalizer: Normalizer, auto: bool, train_ds: Dataset, val_ds: Dataset
) -> tuple[np.ndarray | None, str]:
    """Whether training moves the world positions (``intent.train.workplace_shift``), and why.

    Returns ``(moved, why)``: ``moved`` is ``None`` where nothing is moved, else which validation
    trajectories are moved too (once): those of people who are also in TRAIN, or all where either
    set names nobody.  Reaches of other people are kept as recorded: they already are someone
    working elsewhere.
    """
    if metres == 0:
        return None, "off (intent.train.workplace_shift: 0)"
    if normalizer.shiftable is None:
        if normalizer.mode.startswith("start"):
            return None, f"not applied: {normalizer.mode} inputs have no world positions"
        if normalizer.mode == "both":
            return None, "not applied: both inputs are kept as recorded (start-velocity-world only)"
        how = "; normalisation auto chose it" if auto else ""
        return None, (
            f"not applied: {normalizer.mode} inputs work in the world frame, where the targets are "
            f"(moving them would move the targets){how}"
        )
    if val_ds.subject is None or train_ds.subject is None:
        moved = np.ones(len(val_ds), bool)
    else:
        moved = np.isin(val_ds.subject, train_ds.subject)
    return moved, (
        f"world positions moved by up to {metres:g} m in x and y, a new offset per trajectory and "
        f"epoch; {int(moved.sum())} of {len(val_ds)} validation trajectories moved once"
        + (" (the others are people not in TRAIN)" if not moved.all() else "")
    )


def _every_class(ds: Dataset) -> bool:
    """Whether each named person in ``ds`` has a trajectory of every class."""
    return all(
        set(ds.labels[ds.subject == s].tolist()) == set(range(ds.n_classes))
        for s in np.unique(ds.subject)
    )


def choose_frame(
    train_ds: Dataset, val_ds: Dataset, alpha: float, device: torch.device
) -> tuple[str, dict]:
    """``normalisation auto``: ``velocity`` (the prior on world positions) or ``start-velocity-world``
    (the prior on displacements from the reach's start; the network sees those and world positions).

    The end-point rule is fitted in each frame on the training set and its loss
    (:func:`prior_loss`) taken on the validation set.  Then:

    * that set holds only people the training set does not (whole subjects
      held out, or a ``--val`` of other people): the frame with the lower loss
      wins, the frame in which one person's end points say where another's are;
    * it names exactly 2 people (too few to hold one out for early stopping),
      each with every class: the rule is fitted on each and scored on the
      other, and the lower mean loss wins;
    * it names its people but none is held out otherwise (1 person, or a
      ``--val`` of the same ones): nothing can show that positions in the
      frame carry over from one person to another, so the frame that does not
      depend on where a person works, ``start-velocity-world``;
    * it names nobody: the same, unless world coordinates are clearly better
      even on the random share (loss lower by :data:`WORLD_MARGIN`).  Then the
      targets stay put in the frame while the reach's start moves, as where
      several people's recordings come without their names, and displacements
      would blur them.

    Returns the mode and what the log records.
    """
    seen = set() if train_ds.subject is None else {int(v) for v in train_ds.subject}
    new = set() if val_ds.subject is None else {int(v) for v in val_ds.subject}
    people = bool(seen and new and not seen & new)
    if not people and len(seen) == 2 and _every_class(train_ds):
        a, b = sorted(seen)
        one, other = (train_ds.subset(np.flatnonzero(train_ds.subject == s)) for s in (a, b))
        across = [rule_losses(one, other, alpha, device), rule_losses(other, one, alpha, device)]
        losses = {m: round((across[0][m] + across[1][m]) / 2, 4) for m in FRAMES}
        chosen = min(FRAMES, key=losses.get)
        why = (
            f"TRAIN names 2 people, too few to hold one out for early stopping: the end-point "
            f"rule fitted on each ({a}, {b}) and scored on the other"
        )
        return chosen, {"chosen": chosen, "why": why, "held_out_loss": losses}
    losses = rule_losses(train_ds, val_ds, alpha, device)
    if people:
        chosen = min(FRAMES, key=losses.get)
        who = "held-out person" if len(new) == 1 else "held-out people"
        why = f"the end-point rule's loss on the {len(new)} {who}"
    elif seen:
        chosen = "start-velocity-world"
        why = (
            f"TRAIN names {len(seen)} {'person' if len(seen) == 1 else 'people'} and none is held "
            "out for validation (whole people from 3 on): displacements, which do not depend on "
            "where a person works"
        )
    else:
        world, moved = losses["velocity"], losses["start-velocity-world"]
        lower = 1.0 - world / moved
        chosen = "velocity" if lower > WORLD_MARGIN else "start-velocity-world"
        than = f"{abs(lower):.0%} {'below' if lower > 0 else 'above'}"
        why = (
            "TRAIN names no people, so none are held out; on the held-out recordings the world "
            f"rule's loss is {world:.3f}, {than} the displacement rule's {moved:.3f}: "
            + (
                f"more than {WORLD_MARGIN:.0%} below, so the targets stay put in the frame while "
                "the reach's start moves"
                if chosen == "velocity"
                else f"not {WORLD_MARGIN:.0%} below, so displacements, which do not depend on "
                "where a person works"
            )
        )
    return chosen, {"chosen": chosen, "why": why, "held_out_loss": losses}


def train(
    train_ds: Dataset,
    val_ds: Dataset | None,
    arch: str,
    icfg: IntentConfig,
    out_path: str,
    epochs: int | None = None,
    patience: int | None = None,
    progress: bool = True,
    model_overrides: dict | None = None,
    device: str | None = None,
    watch: Dataset | None = None,
    held_out_by: str | None = None,
) -> dict:
    """Train ``arch`` on ``train_ds`` and write the best checkpoint to ``out_path``; return the training log.

    ``device`` (default ``intent.train.device``): ``auto``, ``cpu`` or ``cuda``.
    The weights are initialised on the CPU and then moved, so one seed gives the
    same initial weights on any device; the checkpoint holds CPU tensors.

    ``watch`` (a network only; its classes and rate those of ``train_ds``): a file whose loss and
    accuracy at the ten cuts are logged after every epoch (``watch_loss``,
    ``watch_accuracy_at``), and never used to choose the epoch: what training does to people
    it does not see, beside what early stopping sees.

    ``held_out_by``: ``val_ds`` was held out of the training recordings by the caller, by this
    rule (``train --augment`` holds out before it makes copies), so that the log says so rather
    than "given (--val)".
    """
    tcfg = icfg.train
    if arch in baselines.BASELINES:
        return _fit_baseline(train_ds, arch, out_path)
    dev = resolve_device(device or tcfg.device)
    torch.set_num_threads(tcfg.threads)
    torch.manual_seed(tcfg.seed)
    rng = np.random.default_rng([tcfg.seed, 0x7A1])
    if val_ds is None:
        held_out_by = tcfg.val_by
        train_ds, val_ds = hold_out_and_say(train_ds, tcfg)
    held_out = held_out_by is not None
    if list(val_ds.class_names) != list(train_ds.class_names):
        raise ValueError(
            f"validation classes {[str(c) for c in val_ds.class_names]} differ from training "
            f"classes {[str(c) for c in train_ds.class_names]} (a CSV in which some class never "
            "occurs: import both with the same --class-names)"
        )
    if abs(val_ds.rate_hz - train_ds.rate_hz) > 1e-9 * train_ds.rate_hz:
        raise ValueError(  # early stopping would judge the epochs on reaches at another speed
            f"the validation recordings are sampled at {val_ds.rate_hz:g} Hz and the training "
            f"recordings at {train_ds.rate_hz:g} Hz: a network's inputs are per sample, so import "
            "both at one --rate"
        )
    max_epochs = epochs or tcfg.max_epochs
    patience = patience or tcfg.patience
    mode, frame = icfg.normalisation, None
    if mode == "auto":
        mode, frame = choose_frame(train_ds, val_ds, tcfg.gamma_alpha, dev)
        print(f"normalisation auto: {mode} ({frame['why']})")
    normalizer = Normalizer.fit(train_ds.trajectories(), mode, train_ds.labels)
    sizes = asdict(icfg.model) | (model_overrides or {})
    prior_note = None
    if sizes.get("end_point_prior") and not (
        arch.startswith("lstm") and normalizer.mode in PRIOR_INPUTS
    ):
        # A documented safe behaviour, said aloud: the prior needs an LSTM and velocity inputs.
        prior_note = (
            f"end_point_prior is off for this model: it needs an LSTM (lstm, lstm-noprep) on "
            f"{' or '.join(PRIOR_INPUTS)} inputs, got {arch} on {normalizer.mode}"
        )
        print(f"note: {prior_note}")
        sizes["end_point_prior"] = False
    heading_note = None
    if sizes.get("heading_prior") and not (sizes["end_point_prior"] and normalizer.relative):
        # The heading term reads displacements from the reach's start: the start-velocity inputs.
        heading_note = (
            "heading_prior is off for this model: it needs the end-point prior on displacements "
            f"(start-velocity or start-velocity-world inputs), got {arch} on {normalizer.mode}"
        )
        print(f"note: {heading_note}")
        sizes["heading_prior"] = False
    if sizes.get("minimum_jerk_prior") and not sizes.get("end_point_prior"):
        # How the prior looks ahead: without a prior there is nothing to look ahead, said aloud.
        print(
            "note: minimum_jerk_prior is off for this model: it says how the end-point prior "
            "looks ahead, and the model has no end-point prior"
        )
        sizes["minimum_jerk_prior"] = False
    cfg = ModelConfig(
        arch=arch,
        n_classes=train_ds.n_classes,
        prep_mode=icfg.prep_mode,
        tf_attention=icfg.tf_attention,
        input_dim=normalizer.channels,
        **sizes,
    )
    xs, _, labels = _inputs(train_ds, normalizer, dev)
    if tcfg.time_warp > 1.0:
        print(f"time warp: each training reach replayed up to {tcfg.time_warp:g}x slower or faster")
        warp_rng = np.random.default_rng([tcfg.seed, 0x7E4])  # its own stream: batches unchanged
        filled = [forward_fill(t)[0] for t in train_ds.trajectories()]
    if tcfg.residual_l2 > 0:
        what = (
            "what the network adds to the end-point prior" if cfg.end_point_prior else "its logits"
        )
        print(f"residual penalty: {tcfg.residual_l2:g} x the mean square of {what}, per prefix")
    vxs, vleads, vlabels = _inputs(val_ds, normalizer, dev)
    watched = None if watch is None else _inputs(watch, normalizer, dev)

    def checked(model) -> dict:
        """Validation loss and accuracy (what chooses the epoch), and the watched file's."""
        val_loss, val_acc = validate(model, cfg, vxs, vleads, vlabels, tcfg.gamma_alpha)
        out = {"val_loss": val_loss, "val_accuracy_at": val_acc.round(4).tolist()}
        if watched is not None:
            w_loss, w_acc = validate(model, cfg, *watched, tcfg.gamma_alpha)
            out |= {"watch_loss": w_loss, "watch_accuracy_at": w_acc.round(4).tolist()}
        return out

    moved, shift_note = workplace_shift(
        tcfg.workplace_shift, normalizer, frame is not None, train_ds, val_ds
    )
    if tcfg.workplace_shift > 0:
        print(f"workplace shift: {shift_note}")
    if moved is not None:
        shift_rng = np.random.default_rng([tcfg.seed, 0x5F1])  # its own stream: batches unchanged
        idx = np.flatnonzero(moved)
        for j, x in zip(
            idx, shift_world([vxs[j] for j in idx], normalizer, tcfg.workplace_shift, shift_rng)
        ):
            vxs[j] = x
    with torch.device("cpu"):
        model = build_model(cfg)
    prior_loss = None
    if cfg.end_point_prior:
        lead = baselines.horizon_samples(train_ds.rate_hz)
        ends = class_end_points(train_ds, relative=normalizer.relative)
        model.prior.set_geometry(ends, normalizer.mean, normalizer.std, lead)
    model.to(dev)
    if cfg.end_point_prior:
        prior_loss = fit_prior(model.prior, xs, labels, tcfg.gamma_alpha)
    model.train()
    lr = tcfg.lr_transformer if arch.startswith("transformer") else tcfg.lr
    optim = torch.optim.Adam(model.parameters(), lr=lr)
    k = 0 if cfg.one_pass_prefixes else tcfg.prefixes_per_trajectory

    log = []
    best = (math.inf, None, -1)
    start = time.perf_counter()
    if cfg.end_point_prior:  # epoch 0: the end-point rule alone, as fitted
        scores = checked(model)
        log.append(
            {"epoch": 0, "train_loss": prior_loss}
            | scores
            | {"seconds": round(time.perf_counter() - start, 1)}
        )
        best = (scores["val_loss"], _cpu_state(model), 0)
    bar = tqdm(range(1, max_epochs + 1), desc=f"train {arch}", unit="epoch", disable=not progress)
    for epoch in bar:
        order = rng.permutation(len(xs))
        exs = xs
        if tcfg.time_warp > 1.0:
            exs = [
                torch.as_tensor(normalizer.apply(f), device=dev)
                for f in warp_time(filled, tcfg.time_warp, warp_rng)
            ]
        if moved is not None:
            exs = shift_world(exs, normalizer, tcfg.workplace_shift, shift_rng)
        total, steps = 0.0, 0
        for lo in range(0, len(order), tcfg.batch_size):
            idx = order[lo : lo + tcfg.batch_size]
            loss = batch_loss(
                model,
                cfg,
                [exs[i] for i in idx],
                labels[idx],
                tcfg.gamma_alpha,
                k,
                rng,
                tcfg.residual_l2,
            )
            optim.zero_grad()
            loss.backward()
            optim.step()
            total += float(loss.detach())
            steps += 1
        scores = checked(model)
        val_loss, val_acc = scores["val_loss"], np.asarray(scores["val_accuracy_at"])
        entry = (
            {"epoch": epoch, "train_loss": total / steps}
            | scores
            | {"seconds": round(time.perf_counter() - start, 1)}
        )
        log.append(entry)
        if val_loss < best[0]:
            best = (val_loss, _cpu_state(model), epoch)
        bar.set_postfix(
            loss=f"{entry['train_loss']:.3f}",
            val_loss=f"{val_loss:.3f}",
            val_acc=f"{val_acc.mean():.3f}",
            best=best[2],
            refresh=False,  # shown with the count of epochs done (it read 0/30 beside epoch 1's figures)
        )
        if epoch - best[2] >= patience:
            break
    model.load_state_dict(best[1])
    model.to("cpu")
    info = {
        "arch": arch,
        "epochs_run": sum(e["epoch"] > 0 for e in log),
        "best_epoch": best[2],
        "budget": {
            "max_epochs": max_epochs,
            "patience": patience,
            "prefixes_per_trajectory": k or "all",
        },
        "stopped_early": len(log) < max_epochs,
        "train_trajectories": len(train_ds),
        "reach_start": start_record(train_ds),  # read by streaming.file_start_note where it is used
        "val_trajectories": len(val_ds),
        "val_held_out_from_train": held_out,
        "val_held_out_by": held_out_by if held_out else "given (--val)",
        "val_subjects": sorted({int(v) for v in val_ds.subject})
        if val_ds.subject is not None
        else None,
        "prefix_scheme": "all prefixes, one pass"
        if cfg.one_pass_prefixes
        else f"{k} sampled prefixes per trajectory and step, each exact",
        "config": asdict(tcfg) | {"normalisation": icfg.normalisation, "lr_used": lr},
        "end_point_prior": _prior_info(model) if cfg.end_point_prior else prior_note or False,
        "heading_prior": _heading_info(model) if cfg.heading_prior else heading_note or False,
        "normalisation_auto": frame,
        "workplace_shift": shift_note,
        "time_warp": f"up to {tcfg.time_warp:g}x slower or faster, a new factor per trajectory and epoch"
        if tcfg.time_warp > 1.0
        else "off (intent.train.time_warp: 1)",
        "device": _device_name(dev),
        "watched": None
        if watch is None
        else {
            "trajectories": len(watch),
            "subjects": None if watch.subject is None else sorted({int(v) for v in watch.subject}),
            "use": "logged after every epoch, never used to choose the epoch",
        },
        "seconds": round(time.perf_counter() - start, 1),
        "log": log,
    }
    checkpoint.save(
        out_path, model, cfg, normalizer, list(train_ds.class_names), train_ds.rate_hz, info
    )
    return info


def _cpu_state(model) -> dict:
    return {k: v.detach().to("cpu", copy=True) for k, v in model.state_dict().items()}


def _prior_info(model) -> dict:
    """The kept model's prior, for the training log."""
    p = model.prior
    return {
        "gain": round(float(p.log_gain.detach().exp()), 4),
        "radius_m": round(float(p.log_radius.detach().exp()), 4),
        "lead_samples": float(p.lead),
        "minimum_jerk": bool(p.minimum_jerk),  # looks to where a minimum-jerk reach stops
        "end_points_m": p.end_points.cpu().numpy().round(4).tolist(),
    }


def _heading_info(model) -> dict:
    """The kept model's heading term, for the training log."""
    p = model.prior
    return {
        "gain": round(float(p.log_heading_gain.detach().exp()), 4),
        "radius_m": round(float(p.log_heading_radius.detach().exp()), 4),
    }


def _fit_baseline(train_ds: Dataset, kind: str, out_path: str) -> dict:
    """Fit a baseline on all of ``train_ds`` (no validation needed) and save it; a training log of its own."""
    start = time.perf_counter()
    fitted = baselines.fit(kind, train_ds)
    baselines.save(out_path, fitted)
    seconds = round(time.perf_counter() - start, 2)
    return {
        "arch": kind,
        "epochs_run": 0,
        "best_epoch": 0,
        "budget": "none (fit)",
        "train_trajectories": len(train_ds),
        "seconds": seconds,
        "scale": [round(v, 6) for v in fitted.scale],  # its p's (a, b)
        "scale_people": fitted.scale_people,  # fit across this many people (0: on its own reaches)
        "log": [],
    }


def _device_name(dev: torch.device) -> str:
    """``cpu (N threads)`` or the GPU's name, for the training log."""
    if dev.type == "cuda":
        return f"cuda ({torch.cuda.get_device_name(dev)})"
    return f"cpu ({torch.get_num_threads()} threads)"
