#!/usr/bin/env python3
"""A per-person adaptation of the network against the constant calibration, on the folds (issue 26).

Issue 26 asks for "a small per-actor adaptation of the network, if plain offsets fall short".
`decouple adapt` refits a model's output layer to one person's neutral takes (runtime/adapt.h: a
ridge regression that pulls B toward the takes' O and the weights toward the model's, of strength
S per frame). For every held-out clip of each `decouple-train cv` run given, with its fold's model,
this adapts on the take cv calibrated it on (the next neutral clip of the same person, and the most
alike one; an expressive clip on the person's first and most alike neutral clip), splits the clip
with the adapted model, and scores it as cv does (mean E* over the model's joints and frames,
activity.csv's mean_expression_deg). Beside it, cv.json's own figures for the constant calibration
on the same takes. The strengths are a sweep: choose on one run, read the others. Writes
experiments/generalisation/adapt.md.

    python3 experiments/generalisation/adapt.py [--strengths 0.003,0.01,0.03,0.1,0.3,1] [runs/generalisation/RUN-cv ...]

From the repository root after run.sh (default: the shipped recipe's draws, runs/generalisation/
mirror-cv and mirror+seed-N-cv); about 20 s per run and strength on 2 cores.
"""

import argparse
import csv
import glob
import json
import os
import subprocess
import sys
import tempfile
from datetime import datetime, timezone

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..", "..")
BIN = os.path.join(ROOT, "build", "bin", "decouple")
TAKES = (("next", "calibrated_on", "e_calibrated_deg"), ("most alike", "calibrated_on_alike", "e_calibrated_alike_deg"))


def run(args):
    """Runs decouple. A failure ends the study with decouple's own line."""
    done = subprocess.run([BIN] + args, capture_output=True, text=True)
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["no message"])[-1]
        sys.exit(f"adapt.py: error: decouple {' '.join(args)}: {last}")


def mean_e(model, clip, work):
    """The clip's mean E* (degrees) over the model's joints, the hips' row (O) left out, as cv scores it."""
    split = os.path.join(work, "split")
    run(["split", model, clip, "--out", split])
    with open(os.path.join(split, "activity.csv"), newline="") as f:
        rows = list(csv.DictReader(f))[1:]
    return sum(float(r["mean_expression_deg"]) for r in rows) / len(rows)


def auc(positives, negatives):
    """The share of (positive, negative) pairs the positive scores above, ties half."""
    pairs = [(p > n) + 0.5 * (p == n) for p in positives for n in negatives]
    return sum(pairs) / len(pairs)


def score_run(run_dir, strengths, work):
    """{(take kind, strength or 'constant'): (neutral E* list, AUC within folds)} for one cv run."""
    with open(os.path.join(run_dir, "cv.json")) as f:
        cv = json.load(f)
    scores = {}
    for fold in cv["per_fold"]:
        model = os.path.join(fold["run"], "model.dcm")
        adapted = {}  # (take, strength) -> model file
        for kind, take_key, constant_key in TAKES:
            for strength in strengths + ["constant"]:
                neutral, expressive = [], []
                for c in fold["clips"]:
                    take = c.get(take_key)
                    if not take:
                        continue
                    if strength == "constant":
                        e = c[constant_key]
                    else:
                        if (take, strength) not in adapted:
                            path = os.path.join(work, f"adapted-{len(adapted)}.dcm")
                            run(["adapt", model, take, "-o", path, "--strength", str(strength)])
                            adapted[(take, strength)] = path
                        e = mean_e(adapted[(take, strength)], c["clip"], work)
                    (expressive if c["expressive"] else neutral).append(e)
                entry = scores.setdefault((kind, strength), ([], []))
                entry[0].extend(neutral)
                if neutral and expressive:
                    entry[1].append(auc(expressive, neutral))
        print(f"adapt.py: {run_dir} fold {fold['fold']} done", file=sys.stderr)
    return {k: (v[0], sum(v[1]) / len(v[1]) if v[1] else None) for k, v in scores.items()}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--strengths", default="0.003,0.01,0.03,0.1,0.3,1")
    parser.add_argument("runs", nargs="*")
    args = parser.parse_args()
    strengths = [float(s) for s in args.strengths.split(",")]
    runs = args.runs or sorted(glob.glob(os.path.join(ROOT, "runs/generalisation/mirror-cv")) +
                               glob.glob(os.path.join(ROOT, "runs/generalisation/mirror+seed-[0-9]*-cv")))
    if not runs:
        sys.exit("adapt.py: error: no cv runs; run experiments/generalisation/run.sh mirror first")
    lines = [
        "# A per-person adaptation of the network against the constant calibration",
        "",
        f"Made by `experiments/generalisation/adapt.py` on {datetime.now(timezone.utc):%Y-%m-%d}. Each held-out clip of the",
        "folds split by its fold's model adapted (`decouple adapt --strength S`: the output layer refitted to",
        "the take) or calibrated (`decouple calibrate`, a constant per joint, cv.json's figures) on one other",
        "neutral clip of the same person: the next in order or the most alike. Mean E* of the neutral clips",
        "(degrees, lower is better) and the AUC of expressive against neutral clips within folds.",
        "",
        "| run | calibrated on | by | neutral clips | mean E* | AUC within folds |",
        "|---|---|---|---|---|---|",
    ]
    means = {}  # (take kind, strength) -> [(mean E*, AUC within folds)] over the runs
    with tempfile.TemporaryDirectory() as work:
        for run_dir in runs:
            name = os.path.basename(os.path.normpath(run_dir))
            for (kind, strength), (neutral, within) in sorted(score_run(run_dir, strengths, work).items(),
                                                               key=lambda kv: (kv[0][0], str(kv[0][1]))):
                by = "a constant per joint" if strength == "constant" else f"adapt, strength {strength:g}"
                lines.append(f"| {name} | {kind} | {by} | {len(neutral)} | {sum(neutral) / len(neutral):.2f} | "
                             f"{'-' if within is None else f'{within:.3f}'} |")
                means.setdefault((kind, by), []).append((sum(neutral) / len(neutral), within))
    lines += ["", f"Over the {len(runs)} runs (mean of each run's figures; the range of mean E* in brackets):", "",
              "| calibrated on | by | mean E* | AUC within folds |", "|---|---|---|---|"]
    for (kind, by), figures in means.items():
        e = [f[0] for f in figures]
        aucs = [f[1] for f in figures if f[1] is not None]
        auc_cell = f"{sum(aucs) / len(aucs):.3f}" if aucs else "-"
        lines.append(f"| {kind} | {by} | {sum(e) / len(e):.2f} ({min(e):.2f}-{max(e):.2f}) | {auc_cell} |")
    out = os.path.join(HERE, "adapt.md")
    with open(out + ".tmp", "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(out + ".tmp", out)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
