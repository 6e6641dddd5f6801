#!/usr/bin/env python3
"""Where the shipped model's mechanics miss Bandai's actor, and whether the mapping makes it.

Bandai's neutral run and dash score 9.6 and 16.7 degrees of mean E* (results.md), most of it at
the elbows, and a calibration on one walk leaves most of it (experiments/calibration). Two
questions, on the clips mapped onto the model's skeleton (`decouple map`) and split there:

1. How far does each arm and leg joint of the actor bend, against what the model predicts?
   Per joint the mean rotation angle of O (the actor) and of B (the network's body mechanics) and
   the mean angle of the raw residual E = O B^-1, degrees, for Bandai's neutral clips and, for
   reference, two CMU runs the model trained on (16_45, 09_11).
2. Could the mapping's twists make it? A rig whose zero pose lies folded (Bandai's) has each
   bone's twist read from the motion (src/motion/retarget.h), and a wrong twist turns a bend about
   the wrong axis. B does not depend on those twists (the joints' positions do not), so the best
   each twist could do is measured directly: per mapped joint a constant turn about its bone
   (a grid of 3 degrees, joints in turn, four sweeps) chosen to bring O closest to B, and the mean
   E* (design.md's activity filter, g = 2, b = 4) before and after. That fit sees B, so it is an
   upper bound on what any choice of twists could give.

Writes experiments/bandai/mechanics.md.

    PYTHONPATH=build/python python3 experiments/bandai/mechanics.py     # after scripts/test.sh
"""

import glob
import os
import subprocess
import sys
import tempfile
from datetime import datetime, timezone

import numpy

import decouple

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..", "..")
sys.path.insert(0, os.path.join(ROOT, "experiments", "generalisation"))
from feature_offsets import conjugate, filtered_angle, qmul, write_report  # noqa: E402 (the study's quaternion helpers)

BIN = os.path.join(ROOT, "build", "bin", "decouple")
MODEL = os.path.join(ROOT, "models", "cmu-neutral-300.dcm")
JOINTS = ("LeftArm", "LeftForeArm", "RightArm", "RightForeArm", "LeftLeg", "RightLeg")


def angle(q):
    """Rotation angles (degrees) of unit quaternions [..., 4]."""
    return numpy.degrees(2 * numpy.arccos(numpy.clip(numpy.abs(q[..., 0]), 0, 1)))


def turn(axis, radians):
    return numpy.concatenate([[numpy.cos(radians / 2)], axis * numpy.sin(radians / 2)])


def layers(source, work):
    """O and B [frames, joints, 4] of `source` on the model's skeleton, its joint names, parents
    and bones."""
    name = os.path.splitext(os.path.basename(source))[0]
    mapped, out = os.path.join(work, name + ".bvh"), os.path.join(work, name)
    subprocess.run([BIN, "map", MODEL, source, "-o", mapped], check=True, capture_output=True)
    subprocess.run([BIN, "split", MODEL, mapped, "--out", out], check=True, capture_output=True)
    o, b = decouple.read_clip(mapped), decouple.read_clip(os.path.join(out, "network.bvh"))
    frames = min(o.frames, b.frames)
    return (numpy.asarray(o.rotations)[:frames], numpy.asarray(b.rotations)[:frames], list(o.joint_names), list(o.parents),
            numpy.asarray(o.offsets))


def best_twists(o, b, parents, offsets):
    """E* [frames, joints, 4] before and after each mapped joint's twist about its bone is fitted
    to B (module docstring), and the twists (degrees, joints that moved)."""
    moving = [j for j in range(1, o.shape[1]) if angle(o[:, j]).max() > 1e-4]  # joints the rig plays
    axis = {}
    for j in moving:
        children = [k for k, p in enumerate(parents) if p == j and numpy.linalg.norm(offsets[k]) > 1e-9]
        if children:
            axis[j] = offsets[children[0]] / numpy.linalg.norm(offsets[children[0]])
    twist = {j: 0.0 for j in axis}

    def residual(j):
        local, p = o[:, j], parents[j]
        if p in twist:
            local = qmul(turn(axis[p], twist[p])[None], local)
        if j in twist:
            local = qmul(local, conjugate(turn(axis[j], twist[j]))[None])
        return qmul(local, conjugate(b[:, j]))

    before = numpy.stack([residual(j) for j in moving], 1)
    grid = numpy.radians(numpy.arange(-180.0, 180.0, 3.0))
    for _ in range(4):
        for j in twist:
            touched = [j] + [k for k in moving if parents[k] == j]
            costs = []
            for t in grid:
                twist[j] = t
                costs.append(sum(angle(residual(k)).mean() for k in touched))
            twist[j] = grid[int(numpy.argmin(costs))]
    after = numpy.stack([residual(j) for j in moving], 1)
    return before, after, {j: numpy.degrees(t) for j, t in twist.items() if abs(t) > 1e-9}


def main():
    data = os.environ.get("DECOUPLE_DATA_DIR", os.path.join(ROOT, "..", "shared", "mocap"))
    clips = sorted(glob.glob(os.path.join(data, "bandai", "neutral", "*.bvh")))
    cmu = [os.path.join(data, "neutral", c + ".bvh") for c in ("16_45", "09_11")]
    if not clips or not all(os.path.exists(c) for c in cmu):
        sys.exit(f"mechanics.py: error: no Bandai neutral clips or CMU runs 16_45, 09_11 in {data}")
    bends = ["| clip | " + " | ".join(f"{j}: O, B, E" for j in JOINTS) + " |", "|---" * (len(JOINTS) + 1) + "|"]
    twists = ["| clip | mean E* | with the best twists | largest twist (joint, degrees) |", "|---|---|---|---|"]
    with tempfile.TemporaryDirectory() as work:
        for source in clips + cmu:
            o, b, names, parents, offsets = layers(source, work)
            name = os.path.splitext(os.path.basename(source))[0]
            cells = []
            for j in JOINTS:
                k = names.index(j)
                cells.append(f"{angle(o[:, k]).mean():.0f}, {angle(b[:, k]).mean():.0f}, {angle(qmul(o[:, k], conjugate(b[:, k]))).mean():.0f}")
            bends.append(f"| {name} | " + " | ".join(cells) + " |")
            before, after, fitted = best_twists(o, b, parents, offsets)
            largest = max(fitted.items(), key=lambda kv: abs(kv[1]), default=None)
            shown = f"{names[largest[0]]} {largest[1]:.0f}" if largest else "none"
            twists.append(f"| {name} | {filtered_angle(before):.2f} | {filtered_angle(after):.2f} | {shown} |")
            print(f"{name}: split", flush=True)
    lines = [
        "# Where the shipped model's mechanics miss Bandai's actor", "",
        f"Made by `experiments/bandai/mechanics.py` on {datetime.now(timezone.utc):%Y-%m-%d} with `models/cmu-neutral-300.dcm`:",
        "Bandai's neutral clips and two CMU runs the model trained on, mapped onto the model's skeleton and split there.", "",
        "How far each joint bends: the mean rotation angle of the actor's pose O and of the network's body mechanics B, and",
        "the mean angle of the residual E = O B^-1 (degrees; the model's rest pose is a T-pose with straight arms and legs):",
        ""] + bends + [
        "", "What the mapping's twists could change: mean E* (degrees, the mapped joints) as mapped and with each joint's twist",
        "about its bone fitted to B (an upper bound: the fit sees the answer). B here is the network's for every joint (a",
        "CMU clip's fingers too, unlike split's default, so the CMU rows are higher than in results.md):", ""] + twists + [
        "", "Reading (2026-12-21). Bandai's actor bends the elbows less than the model predicts, and the more so the faster",
        "the take: walking 13-28 degrees against 30-38, running 47-61 against 93, dashing 83-91 against 129-130, where",
        "CMU's runners bend 87-117 against 104-123. So a constant taken from a walk (about 20 degrees at the elbows) cannot",
        "remove what the run and dash add (32-46), which is why one walk's calibration leaves those clips high",
        "(experiments/calibration). The mapping's twists are not the cause: fitted to B, they lower Bandai's E* by at most",
        "0.5 degrees. It is the actor's own way of carrying the arms at speed against CMU's, which only a model that has",
        "seen such runners, or a calibration with a take of that kind, can tell from a style."]
    write_report(os.path.join(HERE, "mechanics.md"), lines, len(twists) - 2)  # an absolute name: written here


if __name__ == "__main__":
    main()
