#!/usr/bin/env python3
"""Calibration within and across kinds of motion, from a `decouple-train cv` run (issue 26).

The issue warns that a constant taken from one kind of motion (a jog) may not carry to another (a
run, a sneak). cv calibrates each held-out neutral clip on another neutral clip of the same person
(cv.json: `calibrated_on`), so its clips fall into pairs of the same kind (a walk calibrated on a
walk) and of different kinds (a walk on a run). This prints, as Markdown, the mean E* of each
group uncalibrated and calibrated, every pair across kinds, and the clips by whether their
calibration clip moves unlike them (the speed rule by which a split warns).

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


# A clip moves unlike a take when their speeds differ by both this factor and this margin (actor
# heights a second): kUnlikeSpeedRatio and kUnlikeSpeedMargin of infer/runtime/actor_constants.h,
# the rule by which a split warns.
UNLIKE_RATIO, UNLIKE_MARGIN = 2.0, 0.25


def unlike(a, b):
    slower, faster = sorted((a, b))
    return faster - slower > UNLIKE_MARGIN and faster > UNLIKE_RATIO * slower


def by_speed(cv):
    """Rows (calibration, like or unlike, clips, mean E* uncalibrated, calibrated, how many worse)
    of the calibrated neutral clips by whether their calibration clip moves unlike them, for the
    next clip in order and the most alike one (cv.json from before clip speeds: no rows)."""
    rows = []
    for name, on, score in (("the next other clip", "calibrated_on", "e_calibrated_deg"),
                            ("the most alike other clip", "calibrated_on_alike", "e_calibrated_alike_deg")):
        groups = {"like": [], "unlike": []}
        for fold in cv["per_fold"]:
            speed = {c["clip"]: c.get("speed") for c in fold["clips"]}
            for c in fold["clips"]:
                if c["expressive"] or c.get(score) is None or speed.get(c["clip"]) is None:
                    continue
                groups["unlike" if unlike(speed[c["clip"]], speed[c[on]]) else "like"].append((c["e_deg"], c[score]))
        for key in ("like", "unlike"):
            g = groups[key]
            if g:
                rows.append((name, key, len(g), mean([e for e, _ in g]), mean([e for _, e in g]), sum(e > u for u, e in g)))
    return rows


def runs_by_training(cv, descriptions):
    """Rows (fold, held-out people, run clips its model trained on, held-out runs, their mean E*
    uncalibrated, calibrated on the most alike clip) for the folds that hold runs out: how much a
    model's B of a run rests on the runs it saw. Every neutral clip is held out in exactly one
    fold, so a fold trained on the runs of every other fold."""
    runs = {f["fold"]: [c for c in f["clips"] if not c["expressive"] and kind(c["clip"], descriptions) == "run"]
            for f in cv["per_fold"]}
    rows = []
    for fold in cv["per_fold"]:
        held = runs[fold["fold"]]
        if held:
            trained = sum(len(r) for k, r in runs.items() if k != fold["fold"])
            alike = [c["e_calibrated_alike_deg"] for c in held if c.get("e_calibrated_alike_deg") is not None]
            rows.append((fold["fold"], ", ".join(fold["subjects"]), trained, len(held), mean([c["e_deg"] for c in held]),
                         mean(alike)))
    return rows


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
    rows = by_speed(cv)
    if rows:
        print()
        print("By speed (how fast the hips travel, actor heights a second): a calibration clip unlike the clip scored moves")
        print(f"more than {UNLIKE_RATIO:g} times faster or slower and by more than {UNLIKE_MARGIN:g}, the rule by which a split warns:")
        print()
        print("| calibrated on | its speed | clips | mean E* uncalibrated | calibrated | clips worse calibrated |")
        print("|---|---|---|---|---|---|")
        for name, key, n, before, after, worse in rows:
            print(f"| {name} | {key} the clip's | {n} | {before:.2f} | {after:.2f} | {worse} |")
    print()
    print("Held-out runs and jogs by how many runs and jogs their fold's model trained on:")
    print()
    print("| fold | held-out people | runs trained on | held-out runs | mean E* uncalibrated | calibrated on the most alike clip |")
    print("|---|---|---|---|---|---|")
    for fold, people, trained, held, before, after in runs_by_training(cv, descriptions):
        print(f"| {fold} | {people} | {trained} | {held} | {before:.2f} | {after:.2f} |")


if __name__ == "__main__":
    main()
