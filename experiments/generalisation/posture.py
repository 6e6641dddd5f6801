#!/usr/bin/env python3
"""How much of each joint's pose is the person's own posture: the neutral trials of people.yaml
(every CMU and HDM05 person in ../shared/mocap), per joint, the spread of its rotation within a
take, between the takes of one person (their take means) and between people (their means).

A joint that barely moves within a take and whose mean differs between people (CMU's fingers and
thumbs) is posture no model of motion can predict for someone it never saw: uncalibrated, it
stays in E* of a held-out person's neutral takes, and only a calibration of that person can take
it out (if their takes agree with each other). Writes experiments/generalisation/posture.md.

    PYTHONPATH=build/python python3 experiments/generalisation/posture.py    # from the repository root

Angles are in degrees: the mean over frames (takes, people) of the angle between a rotation and
their mean (the normalised sum of the quaternions put in one hemisphere).
"""

import glob
import os
import sys
from datetime import datetime, timezone

import numpy
import yaml

import decouple

HERE = os.path.dirname(os.path.abspath(__file__))


def mean_rotation(q):
    """q [n, 4] unit quaternions (w, x, y, z) near each other: their chordal mean."""
    q = q * numpy.where(q @ q[0] < 0, -1.0, 1.0)[:, None]
    m = q.sum(0)
    return m / numpy.linalg.norm(m)


def spread(q, m):
    """The mean angle (degrees) between the rotations q [n, 4] and m [4]."""
    return float(numpy.degrees(2 * numpy.arccos(numpy.clip(numpy.abs(q @ m), 0, 1))).mean())


def person_of(path):
    """CMU's subject (02 of 02_01.amc) or HDM05's actor (HDM_bd), as decouple-train cv names them."""
    name = os.path.basename(path)
    return "_".join(name.split("_")[:2]) if name.startswith("HDM_") else name.split("_")[0]


def neutral_takes(data):
    with open(os.path.join(HERE, "people.yaml")) as f:
        config = yaml.safe_load(f)
    paths = []
    for pattern in config["data"]["neutral"]["clips"]:
        paths += sorted(glob.glob(os.path.join(data, pattern)))
    if not paths:
        sys.exit(f"posture.py: error: no neutral clip of people.yaml found in {data} (set DECOUPLE_DATA_DIR)")
    return paths


def main():
    data = os.environ.get("DECOUPLE_DATA_DIR", os.path.join(HERE, "..", "..", "..", "shared", "mocap"))
    takes = {}  # person -> [take mean [joints, 4]]
    within = {}  # joint -> [spread within each take]
    names = None
    for path in neutral_takes(data):
        clip = decouple.read_clip(path)
        if names is None:
            names = [n for n in clip.joint_names if n not in (clip.joint_names[0], "Hips")]
        index = list(clip.joint_names)
        r = numpy.asarray(clip.rotations)
        means = []
        for j in names:
            q = r[:, index.index(j)]
            m = mean_rotation(q)
            within.setdefault(j, []).append(spread(q, m))
            means.append(m)
        takes.setdefault(person_of(path), []).append(numpy.array(means))
    rows = []
    for k, j in enumerate(names):
        person_means, between_takes = [], []
        for person, ms in takes.items():
            q = numpy.array([m[k] for m in ms])
            pm = mean_rotation(q)
            person_means.append(pm)
            if len(ms) > 1:
                between_takes.append(spread(q, pm))
        pm = numpy.array(person_means)
        rows.append((j, numpy.mean(within[j]), numpy.mean(between_takes), spread(pm, mean_rotation(pm))))
    rows.sort(key=lambda row: -row[3])
    count = sum(len(v) for v in takes.values())
    lines = [
        "# How much of each joint is the person's own posture",
        "",
        f"Made by `experiments/generalisation/posture.py` on {datetime.now(timezone.utc):%Y-%m-%d} from the {count} neutral takes",
        f"of people.yaml ({len(takes)} people). Per joint, in degrees: how far its rotation strays from its mean within a take",
        "(mean over takes), how far a person's take means stray from the person's mean (mean over the people with",
        "two takes or more), and how far the people's means stray from the mean of all of them. A joint with a small",
        "first column and a large last one is posture: it barely moves, and differs from person to person.",
        "",
        "| joint | within a take | between a person's takes | between people |",
        "|---|---|---|---|",
    ]
    lines += [f"| {j} | {a:.1f} | {b:.1f} | {c:.1f} |" for j, a, b, c in rows]
    out = os.path.join(HERE, "posture.md")
    with open(out + ".part", "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(out + ".part", out)
    print(f"wrote {out}: {len(rows)} joints, {count} takes of {len(takes)} people")


if __name__ == "__main__":
    main()
