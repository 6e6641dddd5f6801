#!/usr/bin/env python3
"""Which part of a person's constant carries to another kind of motion (issue 26).

A split warns when its clip moves unlike every take of its calibration (more than twice as fast or
as slow), because a constant taken from one kind of motion need not carry to another. This asks
where in the body it does and does not. For every held-out neutral clip of each `decouple-train
cv` run given (calibrated, as cv does, on the next neutral clip of the same person, the fold's
model), and for Bandai's actor with the shipped model (calibrated on its long neutral walk, scored
on its six other neutral clips), it calibrates with `decouple calibrate`, splits with and without
`--actor`, and averages each body part's mean E* (activity.csv's mean_expression_deg, the angle cv
scores) over the clips whose split warned (unlike) and those whose split did not (like). Writes
experiments/generalisation/carry.md.

    PYTHONPATH=build/python python3 experiments/generalisation/carry.py [runs/generalisation/RUN-cv ...]

From the repository root after run.sh (default: the shipped recipe's draws, runs/generalisation/
mirror-cv and mirror+seed-N-cv); about 35 s per run on 2 cores. Needs the Python module for the body parts of each rig.
"""

import collections
import csv
import glob
import json
import os
import re
import subprocess
import sys
import tempfile
from datetime import datetime, timezone

import decouple

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..", "..")
BIN = os.path.join(ROOT, "build", "bin", "decouple")
PARTS = ("legs", "spine", "head", "arms", "hands")  # Model.body_parts; CMU's arms and hands hold the fingers and thumbs


def run(args):
    """Runs decouple; its stderr (a split's warnings). A failure ends the study with decouple's own line."""
    done = subprocess.run([BIN] + args, capture_output=True, text=True)
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["no message"])[-1]
        sys.exit(f"carry.py: error: decouple {' '.join(args)}: {last}")
    return done.stderr


def score(model, clip, take, work):
    """({joint: mean E* uncalibrated}, {joint: calibrated on take}, whether the split warned)."""
    actor = os.path.join(work, "actor.yaml")
    run(["calibrate", model, take, "-o", actor])
    out = {}
    warned = False
    for key, extra in (("uncalibrated", []), ("calibrated", ["--actor", actor])):
        split = os.path.join(work, "split")
        warned |= "unlike every take" in run(["split", model, clip, "--out", split] + extra)
        with open(os.path.join(split, "activity.csv"), newline="") as f:
            out[key] = {row["joint"]: float(row["mean_expression_deg"]) for row in csv.DictReader(f)}
    return out["uncalibrated"], out["calibrated"], warned


def parts_of(model, clip):
    """{part: [joint names of clip's rig]} for PARTS (the Python module's Model.body_parts)."""
    m = decouple.load_model(model)
    parts = m.body_parts(decouple.read_clip(clip))  # an AMC's ASF is found beside it, as decouple finds it
    return {p: parts[p] for p in PARTS}


def mean(values):
    values = list(values)
    return sum(values) / len(values) if values else float("nan")


def part_means(clips, joints):
    """(uncalibrated, calibrated): the mean over `clips` [(uncalibrated, calibrated) joint dicts] of
    the mean over `joints`."""
    return (mean(mean(u[j] for j in joints) for u, _ in clips), mean(mean(c[j] for j in joints) for _, c in clips))


def collect(cv_dirs, bandai_model, data, work):
    """{(source, like|unlike): [(uncalibrated, calibrated) per clip]} and the parts of each source."""
    rows = collections.defaultdict(list)
    parts = {}
    for cv_dir in cv_dirs:
        with open(os.path.join(cv_dir, "cv.json")) as f:
            cv = json.load(f)
        for fold in cv["per_fold"]:
            model = os.path.join(cv_dir, f"fold{fold['fold']}", "model.dcm")
            for clip in fold["clips"]:
                if clip["expressive"] or not clip.get("calibrated_on"):
                    continue
                if "CMU and HDM05 folds" not in parts:  # one skeleton for every fold
                    parts["CMU and HDM05 folds"] = parts_of(model, clip["clip"])
                u, c, warned = score(model, clip["clip"], clip["calibrated_on"], work)
                rows[("CMU and HDM05 folds", "unlike" if warned else "like")].append((u, c))
            print(f"carry.py: {os.path.basename(cv_dir)} fold {fold['fold']} scored", file=sys.stderr, flush=True)
    walk = os.path.join(data, "bandai", "neutral", "dataset-1_walk_normal_001.bvh")
    parts["Bandai"] = parts_of(bandai_model, walk)
    for clip in sorted(glob.glob(os.path.join(data, "bandai", "neutral", "*.bvh"))):
        if clip != walk:
            u, c, warned = score(bandai_model, clip, walk, work)
            rows[("Bandai", "unlike" if warned else "like")].append((u, c))
    return rows, parts


def table(rows, parts):
    """Markdown: per source and group, each part's mean E* uncalibrated -> calibrated."""
    lines = ["| clips | group | count | " + " | ".join(PARTS) + " | every joint |", "|---|---|---|" + "---|" * (len(PARTS) + 1)]
    for (source, group), clips in sorted(rows.items()):
        every = [j for p in PARTS for j in parts[source][p]]
        cells = [part_means(clips, parts[source][p]) for p in PARTS] + [part_means(clips, dict.fromkeys(every))]
        lines.append(f"| {source} | {group} | {len(clips)} | " + " | ".join(f"{u:.2f} -> {c:.2f}" for u, c in cells) + " |")
    return "\n".join(lines)


def agreement(rows, parts):
    """A sentence: for the unlike clips, the parts whose calibration helps (lowers mean E*) in
    every source, hurts in every source, or helps in one and hurts in another."""
    verdict = collections.defaultdict(set)
    for (source, group), clips in rows.items():
        if group != "unlike":
            continue
        for part in PARTS:
            u, c = part_means(clips, parts[source][part])
            verdict[part].add("helps" if c < u else "hurts")
    said = {key: [p for p in PARTS if verdict[p] == want] for key, want in
            (("helps", {"helps"}), ("hurts", {"hurts"}), ("disagree", {"helps", "hurts"}))}
    return (f"On the unlike clips the constant helps everywhere in: {', '.join(said['helps']) or 'no part'}; hurts everywhere"
            f" in: {', '.join(said['hurts']) or 'no part'}; helps in one group of people and hurts in the other in:"
            f" {', '.join(said['disagree']) or 'no part'}.")


def main():
    # By default the shipped recipe's draws of the folds (run.sh mirror, mirror+seed-N), not other recipes'.
    shipped = re.compile(r"mirror(\+seed-\d+)?-cv")
    cv_dirs = sys.argv[1:] or sorted(d for d in glob.glob(os.path.join(ROOT, "runs", "generalisation", "mirror*-cv"))
                                     if shipped.fullmatch(os.path.basename(d)) and os.path.exists(os.path.join(d, "cv.json")))
    if not cv_dirs:
        sys.exit("carry.py: error: no cv run found (experiments/generalisation/run.sh mirror first)")
    data = os.environ.get("DECOUPLE_DATA_DIR", os.path.join(ROOT, "..", "shared", "mocap"))
    bandai_model = os.path.join(ROOT, "models", "cmu-neutral-300.dcm")
    with tempfile.TemporaryDirectory() as work:
        rows, parts = collect(cv_dirs, bandai_model, data, work)
    names = ", ".join(f"`{os.path.basename(d.rstrip('/'))}`" for d in cv_dirs)
    text = f"""# Which part of a person's constant carries to another kind of motion

Made by `carry.py` on {datetime.now(timezone.utc):%Y-%m-%d} from {names} (each held-out neutral clip
calibrated on the next neutral clip of its person, with its fold's model) and Bandai's actor (the
shipped model, calibrated on `dataset-1_walk_normal_001`, its six other neutral clips). A clip is
*unlike* when its split warned that it moves unlike every take of its calibration (more than twice
as fast or as slow). Each cell: the part's mean E* (degrees) uncalibrated -> calibrated, the mean over
the clips of the mean over the part's joints; CMU's arms and hands include the fingers and thumbs,
whose posture a split takes from the clip either way.

{table(rows, parts)}

{agreement(rows, parts)}
"""
    with open(os.path.join(HERE, "carry.md.part"), "w") as f:
        f.write(text)
    os.replace(os.path.join(HERE, "carry.md.part"), os.path.join(HERE, "carry.md"))
    print(text)


if __name__ == "__main__":
    main()
