#!/usr/bin/env python3
"""Calibration within and across kinds of motion, from a `decouple-train cv` run (issue 26).

The issue warns that a constant taken from one kind of motion (a jog) may not carry to another (a
run, a sneak). cv calibrates each held-out neutral clip on another neutral clip of the same person
(cv.json: `calibrated_on`), so its clips fall into pairs of the same kind (a walk calibrated on a
walk) and of different kinds (a walk on a run). This prints, as Markdown, the mean E* of each
group uncalibrated and calibrated, and every pair across kinds.

A clip's kind comes from the first words of its description in ../shared/mocap/asf-amc's
MANIFEST.tsv ("walk", "slow walk", "run/jog", ...): walk, run (runs and jogs; HDM05's clips are
all jogs), or the description itself (jumps, squats, a navigation take).

    python3 experiments/generalisation/contents.py runs/generalisation/mirror-cv/cv.json [MANIFEST]
"""

import collections
import csv
import json
import os
import sys


def kinds(manifest):
    """{"SS/SS_TT.amc": description} from the asf-amc MANIFEST (its text before ';' or '[')."""
    out = {}
    with open(manifest, newline="") as f:
        for row in csv.DictReader(f, delimiter="\t"):
            out[row["file"]] = row["description"].split(";")[0].split("[")[0].strip()
    return out


def kind(path, descriptions):
    """walk, run, or the clip's own description."""
    if "/hdm05/" in path:
        return "run"  # every HDM05 clip here is jogLeftCircle4StepsRstart
    text = descriptions.get("/".join(path.split("/")[-2:]), "unknown")
    if text.startswith(("walk", "slow walk")):
        return "walk"
    if text.startswith("run"):
        return "run"
    return text


def mean(values):
    return sum(values) / len(values) if values else float("nan")


def pairs(cv, descriptions):
    """The calibrated neutral clips of cv.json's folds by group ("walk on walk", ...), and those
    calibrated on a clip of another kind with both kinds."""
    groups = collections.defaultdict(list)
    across = []
    for fold in cv["per_fold"]:
        for clip in fold["clips"]:
            if clip["expressive"] or clip.get("e_calibrated_deg") is None:
                continue
            scored, calibration = kind(clip["clip"], descriptions), kind(clip["calibrated_on"], descriptions)
            simple = scored in ("walk", "run") and calibration in ("walk", "run")
            if scored == calibration and simple:
                key = f"{scored} on {scored}"
            elif simple:
                key = f"{scored} on {calibration}"
            else:
                key = "a jump, squats or a navigation take on either side"
            groups[key].append(clip)
            if scored != calibration:
                across.append((clip, scored, calibration))
    return groups, across


def main():
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__)
    cv_json = sys.argv[1]
    manifest = sys.argv[2] if len(sys.argv) == 3 else os.path.join(os.environ.get("DECOUPLE_DATA_DIR", "../shared/mocap"), "asf-amc",
                                                                   "MANIFEST.tsv")
    try:
        with open(cv_json) as f:
            cv = json.load(f)
        descriptions = kinds(manifest)
    except (OSError, ValueError, KeyError) as e:
        sys.exit(f"contents.py: error: {e}")
    try:
        groups, across = pairs(cv, descriptions)
    except (KeyError, TypeError, AttributeError) as e:  # a file that is not what cv writes
        sys.exit(f"contents.py: error: {cv_json}: not a decouple-train cv result (no field {e})")
    order = ["walk on walk", "run on run", "walk on run", "run on walk", "a jump, squats or a navigation take on either side"]
    print("| scored clip on calibration clip | clips | mean E* uncalibrated | calibrated |")
    print("|---|---|---|---|")
    for key in order:
        clips = groups.get(key, [])
        if clips:
            print(f"| {key} | {len(clips)} | {mean([c['e_deg'] for c in clips]):.2f} | {mean([c['e_calibrated_deg'] for c in clips]):.2f} |")
    print()
    print("Every pair of different kinds:")
    print()
    print("| clip | kind | calibrated on | its kind | E* uncalibrated | calibrated |")
    print("|---|---|---|---|---|---|")
    for clip, scored, calibration in across:
        print(f"| {os.path.basename(clip['clip'])} | {scored} | {os.path.basename(clip['calibrated_on'])} | {calibration} | "
              f"{clip['e_deg']:.2f} | {clip['e_calibrated_deg']:.2f} |")


if __name__ == "__main__":
    main()
