"""CLI: ``python -m hrc_viz.intent {train,evaluate,benchmark-splits,loso,adaptation,compare}``.

train             --data TRAIN.npz [--val VAL.npz] --arch A --out MODEL.pt   (writes MODEL.json beside it)
                  [--device auto|cpu|cuda]
evaluate          --model MODEL.pt --data TEST.npz --json OUT.json [--plot XY.png] [--thresholds C ...]
benchmark-splits  --data DIR --out DIR [--epochs N] [--patience N]           (5 architectures x 5 splits, resumable)
loso              --data DIR|FILE --out DIR --arch A [--epochs N] [--augment N]   (leave one subject out)
adaptation        --loso DIR [DIR ...] --data DIR|FILE --out DIR [--ks 0 5 10 20] [--compare DIR]   (new workers)
compare           --data TRAIN.npz --test TEST.npz --out DIR [--archs A ...]   (networks beside the baselines)
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

from hrc_viz.cli import run_command
from hrc_viz.config import load_config
from hrc_viz.data.format import load
from hrc_viz.intent.baselines import BASELINES
from hrc_viz.intent.evaluate import THRESHOLDS
from hrc_viz.intent.inputs import CHOICES as MODES_IN
from hrc_viz.intent.models import ARCHS
from hrc_viz.sweep import LOCAL, ray_address

MODELS = ARCHS + BASELINES  # networks, then the baselines every table shows beside them


def _bounded(what: str, lo: float, hi: float, unit: str, none: float):
    """An argparse type: a number ``lo`` to ``hi`` (``none``: off), named ``what`` in its errors."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(
                f"must be {lo:g} to {hi:g}{unit} ({none:g}: none), got {text}"
            )
        return value

    return parse


# --workplace-shift, --time-warp, --residual-l2: as intent.train.workplace_shift, time_warp and
# residual_l2 in the config
_shift_metres = _bounded("metres", 0.0, 1.0, " m", 0.0)
_warp_factor = _bounded("a factor", 1.0, 10.0, "", 1.0)
_penalty_weight = _bounded("a weight", 0.0, 1e4, "", 0.0)


def _threshold(text: str) -> float:
    """An argparse type: a probability threshold, as ``supervisor.prediction_confidence``."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a probability, got {text!r}") from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"a threshold is a probability, 0 to 1; got {text}")
    return value


def _training_options(parser) -> None:
    """--time-warp and --residual-l2, which train, loso and compare take alike."""
    parser.add_argument(
        "--time-warp",
        type=_warp_factor,
        metavar="W",
        help="replay each training reach up to W times slower or faster, a new factor per "
        "trajectory and epoch (default: intent.train.time_warp; 1: none)",
    )
    parser.add_argument(
        "--residual-l2",
        type=_penalty_weight,
        metavar="R",
        help="weight of the pull of the network towards its end-point prior: R times the mean "
        "square of the logits it adds, per prefix (default: intent.train.residual_l2; 0: none)",
    )


def _icfg(cfg, args):
    icfg = cfg.intent
    changes = {}
    if getattr(args, "normalisation", None):
        changes["normalisation"] = args.normalisation
    train = {}
    if getattr(args, "prefixes", None) is not None:
        train["prefixes_per_trajectory"] = args.prefixes
    if getattr(args, "device", None):
        train["device"] = args.device
    if getattr(args, "workplace_shift", None) is not None:
        train["workplace_shift"] = args.workplace_shift
    if getattr(args, "time_warp", None) is not None:
        train["time_warp"] = args.time_warp
    if getattr(args, "residual_l2", None) is not None:
        train["residual_l2"] = args.residual_l2
    if train:
        changes["train"] = dataclasses.replace(icfg.train, **train)
    return dataclasses.replace(icfg, **changes)


def cmd_train(cfg, args) -> None:
    from hrc_viz.intent.training import train

    train_ds = load(args.data)
    note_lines(args.data, train_ds)  # before the epochs, so that a user can stop and cut again
    val_ds = load(args.val) if args.val else None
    watch, held_out_by = None, None
    if args.watch:
        from hrc_viz.intent.report import refuse_unlike

        if args.arch in BASELINES:
            raise ValueError(
                f"--watch follows a network's epochs and {args.arch} has none: evaluate it on "
                f"{args.watch} instead"
            )
        watch = load(args.watch)
        refuse_unlike(watch, args.watch, train_ds.class_names, train_ds.rate_hz,
                      f"{args.data} has", f"{args.data} at")  # fmt: skip
    if args.augment:
        import numpy as np
        from tqdm import tqdm

        from hrc_viz.data.augment import augment_dataset
        from hrc_viz.intent.training import hold_out_and_say

        if val_ds is None:  # hold out real recordings first: no copy of one may validate
            held_out_by = cfg.intent.train.val_by
            train_ds, val_ds = hold_out_and_say(train_ds, cfg.intent.train)
        with tqdm(total=args.augment, desc="augment TRAIN", unit="traj") as bar:
            train_ds = augment_dataset(
                train_ds, args.augment, cfg.augment, cfg.dmp, np.random.default_rng(0), bar
            )
    icfg = _icfg(cfg, args)
    people = set() if train_ds.subject is None else set(train_ds.subject.tolist())
    alone = len(people) == 1 and args.arch not in BASELINES  # the two options train networks
    if alone and icfg.train.time_warp == 1.0 and icfg.train.workplace_shift == 0.0:
        print(
            f"note: {args.data} holds one person's reaches, so nothing in it shows whether the "
            "people to be recognised move at this pace or work in this place; "
            f"`python -m hrc_viz.data info {args.data} NEW.npz` on a few of their recordings "
            "tells, and names --time-warp or --workplace-shift where they differ"
        )
    info = train(
        train_ds,
        val_ds,
        args.arch,
        icfg,
        args.out,
        epochs=args.epochs,
        patience=args.patience,
        watch=watch,
        held_out_by=held_out_by,
    )
    Path(args.out).with_suffix(".json").write_text(json.dumps(info, indent=2) + "\n")
    if not info["log"]:  # a baseline: fit, no epochs
        people = info["scale_people"]
        how = (
            f"across {people} people, each held out in turn and scored by the rule fit on the others"
            if people
            else "on its own reaches (no two people named: on a new person it may be surer "
            "than it is right)"
        )
        a, b = info["scale"]
        print(
            f"wrote {args.out}: {args.arch} fit on {info['train_trajectories']} trajectories; "
            f"its p's scale (a, b) = ({a:.4g}, {b:.4g}) fit {how}"
        )
        return
    last = next(e for e in info["log"] if e["epoch"] == info["best_epoch"])
    prior = info.get("end_point_prior")
    which = "minimum-jerk " if isinstance(prior, dict) and prior.get("minimum_jerk") else ""
    rule = (
        f" (before any epoch: the {which}end-point prior alone)" if info["best_epoch"] == 0 else ""
    )
    print(
        f"wrote {args.out}: best epoch {info['best_epoch']}{rule} of {info['epochs_run']} "
        f"(budget {info['budget']['max_epochs']} epochs, patience {info['budget']['patience']}), "
        f"{info['seconds']:.0f} s"
    )
    print(
        "validation accuracy at 10 %..100 %: "
        + " ".join(f"{a:.2f}" for a in last["val_accuracy_at"])
    )
    if watch is not None:
        from hrc_viz.intent import watch as watching

        png = Path(args.out).with_suffix(".watch.png")
        watching.plot(info, png, Path(args.watch).name)
        print(watching.summary(info, args.watch))
        print(f"wrote {png}")


def cmd_evaluate(cfg, args) -> None:
    from hrc_viz.intent.report import evaluate_file

    result = evaluate_file(args.model, args.data, args.json, args.plot, cfg, args.thresholds)
    print("accuracy at 10 %..100 %: " + " ".join(f"{a:.2f}" for a in result["accuracy_at"]))
    if result["arch"] in BASELINES and not result["rule_probabilities"]:
        print(
            "confidence: 1 after every sample (a baseline always sure names one class: "
            "intent.rule_probabilities is false)"
        )
    else:
        print("confidence at 10 %..100 %: " + " ".join(f"{a:.2f}" for a in result["confidence_at"]))
        if result["arch"] in BASELINES:
            print(
                "  (a baseline: its p is the softmax of its scores, intent.rule_probabilities; "
                "its class is its own)"
            )
        print(
            f"log-loss (mean -log p of the true class, every sample): {result['log_loss']:.3f} "
            f"(a uniform guess: {result['log_loss_uniform']:.3f})"
        )
    s = result["settle"]
    print(
        f"right-and-stays-right after (median, quartiles): {s['median']} ({s['q1']}-{s['q3']}); never: {s['never']:.1%}"
    )
    print(told_line(result["told"]))
    others = {
        c: t
        for c, t in result.get("told_by_threshold", {}).items()
        if t["confidence"] != result["told"]["confidence"]
    }
    if others:
        print("with another supervisor.prediction_confidence (a --config overlay):")
        for t in others.values():
            print("  " + told_line(t))
    for line in person_lines(result):
        print(line)
    note_lines(args.data)
    from hrc_viz.intent.streaming import file_start_note

    if note := file_start_note(args.model, cfg.onset.rest_lookback):
        print(note)  # what the model learnt from, beside what the file holds


def note_lines(path: str | Path, ds=None) -> None:
    """Say so where a file's reaches rest still at their ends (the accuracy at each share of a
    trajectory is then not at that share of the motion: ``data trim``) or begin in mid-motion
    (unlike the cell's reaches, which begin at the rest): ``data.trim.notes``."""
    from hrc_viz.data.format import load
    from hrc_viz.data.trim import notes

    for note in notes(load(path) if ds is None else ds, str(path)):
        print(note)


def person_lines(result: dict) -> list[str]:
    """``evaluate``'s lines on each person of the test file, and the worst at each cut (none for
    a file of one person or of unnamed ones)."""
    if "per_subject" not in result:
        return []
    acc, n = result["per_subject"], result["n_per_subject"]
    wrong = result["told_wrong_per_subject"]
    width = max(len(f"person {s} ({n[s]})") for s in acc)
    lines = [
        f"each of the {len(acc)} people (their reaches): accuracy at 10 %..100 %; the share of their "
        "reaches in which the robot would be told a wrong slot"
    ]
    for s, a in acc.items():
        label = f"person {s} ({n[s]})".ljust(width)
        lines.append(f"  {label}: " + " ".join(f"{v:.2f}" for v in a) + f"; {wrong[s]:.0%}")
    worst = result["worst_subject_at"]
    lines.append(
        "  the worst person at each cut (who): "
        + " ".join(f"{w['accuracy']:.2f} ({w['subject']})" for w in worst)
    )
    return lines


def told_line(t: dict) -> str:
    """``evaluate``'s line on what the supervisor's filter would have told the robot."""
    r = t["right_at"]
    at = (
        ""
        if r["median"] is None
        else f"; right slot first named after {r['median']:.0%} of the motion ({r['q1']:.0%}-{r['q3']:.0%})"
    )
    return (
        f"the robot would be told (p >= {t['confidence']:g} for {t['hold_samples']} samples): a wrong slot "
        f"in {t['wrong']:.0%} of reaches (first named wrong in {t['first_wrong']:.0%}), never the right one "
        f"in {t['never_right']:.0%}{at}"
    )


def cmd_benchmark(cfg, args) -> None:
    from hrc_viz.intent.report import benchmark_splits

    table = benchmark_splits(
        cfg,
        _icfg(cfg, args),
        Path(args.data),
        Path(args.out),
        args.archs,
        args.splits,
        args.epochs,
        args.patience,
        ray=ray_address(args.ray),
    )
    print(table)


def cmd_loso(cfg, args) -> None:
    from hrc_viz.intent.report import leave_one_subject_out

    summary = leave_one_subject_out(
        cfg,
        _icfg(cfg, args),
        Path(args.data),
        Path(args.out),
        args.arch,
        args.epochs,
        args.patience,
        ray=ray_address(args.ray),
        augment=args.augment,
    )
    print((Path(args.out) / "loso.md").read_text(), end="")
    print(f"wrote {args.out}/loso.{{json,md,png}} over {len(summary['per_subject'])} subjects")
    if Path(args.data).is_file():  # a user's own file, not a generate directory
        note_lines(args.data)


def cmd_adaptation(cfg, args) -> None:
    from hrc_viz.intent.adapt_eval import adaptation_curve, adaptation_models

    if len(args.loso) > 1:  # several models: each in a folder of its own, and one table and plot
        results = adaptation_models(
            [Path(d) for d in args.loso], Path(args.data), Path(args.out), args.ks,
            cfg.intent.adapt, cfg.supervisor, args.compare, cfg.intent.rule_probabilities,
        )  # fmt: skip
        print((Path(args.out) / "adaptation.md").read_text(), end="")
        print(
            f"wrote {args.out}/adaptation.{{md,png}} and each model's in "
            + ", ".join(f"{args.out}/{name}/" for name in results)
        )
        return
    result = adaptation_curve(
        Path(args.loso[0]), Path(args.data), Path(args.out), args.ks, cfg.intent.adapt,
        cfg.supervisor, args.compare, cfg.intent.rule_probabilities,
    )  # fmt: skip
    print((Path(args.out) / "adaptation.md").read_text(), end="")
    print(f"wrote {args.out}/adaptation.{{json,md,png}} over {len(result['per_subject'])} subjects")


def cmd_compare(cfg, args) -> None:
    from hrc_viz.intent.compare import DEFAULT_ARCHS, compare

    compare(
        cfg,
        _icfg(cfg, args),
        Path(args.data),
        Path(args.test),
        Path(args.out),
        args.archs or DEFAULT_ARCHS,
        args.epochs,
        args.patience,
        Path(args.val) if args.val else None,
        ray=ray_address(args.ray),
    )
    print((Path(args.out) / "compare.md").read_text(), end="")
    print(f"wrote {args.out}/compare.{{json,md,png}} and each model in {args.out}/ARCH/")
    for name in dict.fromkeys([args.test, args.data]):  # what the table is of, what trained on
        note_lines(name)


def _device_option(parser) -> None:
    parser.add_argument(
        "--device",
        choices=("auto", "cpu", "cuda"),
        help="where training runs (default: intent.train.device); auto: a CUDA GPU where torch sees one",
    )


def _ray_option(parser, what: str) -> None:
    parser.add_argument(
        "--ray",
        nargs="?",
        const=LOCAL,
        metavar="ADDRESS",
        help=f"run {what} on Ray: a local one, or the cluster at ADDRESS (RAY_ADDRESS if none is "
        "given); each task asks intent.train.threads CPUs, and one GPU with --device cuda",
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m hrc_viz.intent",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--config", metavar="FILE", help="YAML laid over the shipped config.yaml")
    sub = parser.add_subparsers(dest="command", required=True)
    tr = sub.add_parser("train", help="train one model")
    tr.add_argument("--data", required=True, metavar="TRAIN.npz")
    tr.add_argument(
        "--val", metavar="VAL.npz", help="validation set (default: a seeded share of TRAIN)"
    )
    tr.add_argument(
        "--arch", required=True, choices=MODELS, help="a network, or a baseline (fit, no epochs)"
    )
    tr.add_argument("--out", required=True, metavar="MODEL.pt")
    tr.add_argument("--epochs", type=int, help="epoch budget (default: intent.train.max_epochs)")
    tr.add_argument(
        "--patience", type=int, help="early-stopping patience (default: intent.train.patience)"
    )
    tr.add_argument(
        "--prefixes", type=int, help="prefixes sampled per trajectory and step (default: config)"
    )
    tr.add_argument("--normalisation", choices=MODES_IN)
    tr.add_argument(
        "--workplace-shift",
        type=_shift_metres,
        metavar="M",
        help="half-width in metres of the random x, y offset given to the world positions of "
        "start-velocity-world inputs (default: intent.train.workplace_shift; 0: none)",
    )
    tr.add_argument(
        "--watch",
        metavar="NEW.npz",
        help="recordings (of a new person) scored after every epoch and never used to choose it: "
        "the log keeps the figures, MODEL.watch.png plots them beside validation",
    )
    _training_options(tr)
    tr.add_argument(
        "--augment",
        type=int,
        metavar="N",
        help="grow TRAIN to N trajectories with DMP copies first (scales from TRAIN itself); "
        "the validation set stays real (without --val, the share is held out before augmenting)",
    )
    _device_option(tr)
    ev = sub.add_parser("evaluate", help="evaluate a model on a dataset")
    ev.add_argument("--model", required=True)
    ev.add_argument("--data", required=True)
    ev.add_argument("--json", required=True, metavar="OUT.json")
    ev.add_argument(
        "--plot", metavar="XY.png", help="Figure 6-style plot: green where right, red where wrong"
    )
    ev.add_argument(
        "--thresholds",
        type=_threshold,
        nargs="+",
        metavar="C",
        default=list(THRESHOLDS),
        help="for a network, also say what the robot would be told with "
        "supervisor.prediction_confidence at each C (default: %(default)s)",
    )
    bs = sub.add_parser(
        "benchmark-splits", help="the whole protocol: architectures x splits (resumable)"
    )
    bs.add_argument(
        "--data", required=True, metavar="DIR", help="output of python -m hrc_viz.data generate"
    )
    bs.add_argument("--out", required=True, metavar="DIR")
    bs.add_argument("--archs", nargs="+", choices=MODELS, default=list(MODELS))
    bs.add_argument("--splits", nargs="+", type=int, default=[1, 2, 3, 4, 5])
    bs.add_argument("--epochs", type=int)
    bs.add_argument("--patience", type=int)
    bs.add_argument("--prefixes", type=int)
    _device_option(bs)
    _ray_option(bs, "the (split, architecture) tasks")
    lo = sub.add_parser("loso", help="leave-one-subject-out evaluation")
    lo.add_argument(
        "--data",
        required=True,
        metavar="PATH",
        help="a directory of python -m hrc_viz.data generate, or a dataset file that names "
        "who made each recording (import-csv with a subject column, subset)",
    )
    lo.add_argument("--out", required=True, metavar="DIR")
    lo.add_argument("--arch", default="lstm", choices=MODELS)
    lo.add_argument("--epochs", type=int)
    lo.add_argument("--patience", type=int)
    lo.add_argument("--normalisation", choices=MODES_IN)
    lo.add_argument(
        "--augment",
        type=int,
        metavar="N",
        help="grow each fold's training people to N trajectories with DMP copies "
        "(default: augment.train + augment.val; 0: train on the recordings as they are)",
    )
    _training_options(lo)
    _device_option(lo)
    _ray_option(lo, "the folds")
    ad = sub.add_parser(
        "adaptation",
        help="online adaptation on new workers: accuracy after adapting on k of their reaches",
    )
    ad.add_argument(
        "--loso",
        required=True,
        nargs="+",
        metavar="DIR",
        help="output of loso (an LSTM's, or a fitted rule's: --arch end-point); several: each "
        "adapted in OUT/ARCH/, beside one another in OUT/adaptation.md and .png",
    )
    ad.add_argument("--data", required=True, metavar="PATH", help="the data loso ran on")
    ad.add_argument("--out", required=True, metavar="DIR")
    ad.add_argument("--ks", nargs="+", type=int, default=[0, 5, 10, 20])
    ad.add_argument(
        "--compare",
        metavar="DIR",
        help="another loso output (e.g. of --arch end-point): its row on the same reaches, not adapted",
    )
    co = sub.add_parser(
        "compare",
        help="networks and baselines trained on one file, tested on another: one table",
        description="Trains each model of --archs on TRAIN as train does (early stopping on a "
        "share of TRAIN, whole people where it names 3 or more, or on --val), evaluates each on "
        "TEST, and writes DIR/compare.md (a row per model, and where each network is below the "
        "best baseline), compare.json and compare.png (accuracy vs motion seen). Resumable: a "
        "model already in DIR made with the same settings is reused.",
    )
    co.add_argument("--data", required=True, metavar="TRAIN.npz")
    co.add_argument("--test", required=True, metavar="TEST.npz", help="ideally people not in TRAIN")
    co.add_argument("--val", metavar="VAL.npz", help="validation set (default: a share of TRAIN)")
    co.add_argument("--out", required=True, metavar="DIR")
    co.add_argument(
        "--archs",
        nargs="+",
        choices=MODELS,
        help="networks and baselines (default: lstm and the seven baselines)",
    )
    co.add_argument("--epochs", type=int, help="epoch budget (default: intent.train.max_epochs)")
    co.add_argument("--patience", type=int, help="early-stopping patience (default: config)")
    co.add_argument("--normalisation", choices=MODES_IN)
    _training_options(co)
    _device_option(co)
    _ray_option(co, "the models")
    args = parser.parse_args(argv)
    commands = {
        "train": cmd_train,
        "evaluate": cmd_evaluate,
        "benchmark-splits": cmd_benchmark,
        "loso": cmd_loso,
        "adaptation": cmd_adaptation,
        "compare": cmd_compare,
    }
    # ConfigError, DatasetError and CheckpointError are ValueErrors
    return run_command(lambda: commands[args.command](load_config(args.config), args), ValueError)


if __name__ == "__main__":
    raise SystemExit(main())
