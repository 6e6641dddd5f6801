#!/usr/bin/env python3
"""Does an actor's offset that follows the motion calibrate better than a constant one?

Issue 26 asks whether what is constant about a person depends on the dynamics features (speed,
gait). On every fold of the shipped recipe's cross-validation (runs/generalisation/mirror-cv, made
by run.sh mirror), each held-out clip is split by its fold's model; its raw residual E = O B^-1
per joint is calibrated on another neutral clip of the same person (as decouple-train cv pairs
them) in two ways:

- constant: per joint, the mean of log E over the calibration take (a rotation vector);
- linear: per joint, log E = c + W f, f the take's dynamics features (decouple features with the
  fold's config), fitted by ridge regression (penalty LAMBDA on W, features standardised on the
  calibration take), for LAMBDA in 100, 1000, 10000;
- auto (what `--actor auto` would do, no calibration take): per joint, the mean of log E over
  the clip's own quietest quarter of 1 s windows (those where E changes least).

Each residual E exp(-prediction) then goes through the activity filter of design.md (g = 2,
b = 4: E* = E^A) and is scored as the cv scores: mean angle of E* over the joints and frames,
then over clips; AUC of expressive against neutral clips within each fold. Writes
experiments/generalisation/feature_offsets.md.

With --bandai, the same calibrations of the shipped model on Bandai's actor (another rig, mapped
with decouple map): calibrated on one neutral walk (the issue's protocol) and on several contents
(each neutral clip on the six others, each expressive clip on all seven), with the offset
constant, following the hips' velocity alone, or following every feature; and, from several
takes, each frame's constant as the takes' constants weighted by how near the frame's hips
velocity is to each take's (a Gaussian of one standard deviation, fixed before measuring). Writes
experiments/generalisation/feature_offsets_bandai.md.

    PYTHONPATH=build/python python3 experiments/generalisation/feature_offsets.py   # after run.sh mirror
    PYTHONPATH=build/python python3 experiments/generalisation/feature_offsets.py --bandai
"""

import glob
import json
import os
import subprocess
import sys
import tempfile
from datetime import datetime, timezone

import numpy

import decouple

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..", "..")
CV = os.path.join(ROOT, "runs", "generalisation", "mirror-cv")
BIN = os.path.join(ROOT, "build", "bin", "decouple")
LAMBDAS = (100.0, 1000.0, 10000.0)


def qmul(a, b):
    w1, x1, y1, z1 = numpy.moveaxis(a, -1, 0)
    w2, x2, y2, z2 = numpy.moveaxis(b, -1, 0)
    return numpy.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2], -1)


def conjugate(q):
    return q * numpy.array([1.0, -1.0, -1.0, -1.0])


def log(q):
    """Unit quaternions [..., 4] to rotation vectors [..., 3] (radians), shortest way round."""
    q = q * numpy.where(q[..., :1] < 0, -1.0, 1.0)
    s = numpy.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    angle = 2 * numpy.arctan2(s, q[..., :1])
    return q[..., 1:] * numpy.where(s > 1e-12, angle / numpy.maximum(s, 1e-12), 2.0)


def exp(r):
    a = numpy.linalg.norm(r, axis=-1, keepdims=True)
    axis = numpy.where(a > 1e-12, r / numpy.maximum(a, 1e-12), 0.0)
    return numpy.concatenate([numpy.cos(a / 2), axis * numpy.sin(a / 2)], -1)


def filtered_angle(q):
    """The mean angle (degrees) of E* = E^A, A = clamp((tanh(angle) 2)^4, 0, 1) (design.md)."""
    theta = 2 * numpy.arccos(numpy.clip(numpy.abs(q[..., 0]), 0, 1))
    activity = numpy.clip((numpy.tanh(theta) * 2.0) ** 4, 0, 1)
    return float(numpy.degrees(activity * theta).mean())


def residual(source, run, work, model=None, config=None):
    """E [frames, joints, 4] of `source` split by the run's model (root and hips left out), and its
    dynamics features [frames, dimension]; `model` and `config` name them when they are not the
    run folder's model.dcm and config.yaml."""
    out = os.path.join(work, os.path.basename(source))
    subprocess.run([BIN, "split", model or os.path.join(run, "model.dcm"), source, "--out", out], check=True, capture_output=True)
    csv = out + ".features.csv"
    subprocess.run([BIN, "features", source, "--config", config or os.path.join(run, "config.yaml"), "--csv", csv], check=True,
                   capture_output=True)
    clip, network = decouple.read_clip(source), decouple.read_clip(os.path.join(out, "network.bvh"))
    names = list(network.joint_names)
    index = list(clip.joint_names)
    o = numpy.asarray(clip.rotations)[:, [index.index(n) for n in names]]
    b = numpy.asarray(network.rotations)
    frames = min(len(o), len(b))
    keep = [j for j, n in enumerate(names) if j != 0 and n != "Hips"]
    e = qmul(o[:frames], conjugate(b[:frames]))[:, keep]
    features = numpy.genfromtxt(csv, delimiter=",", skip_header=1)[:frames, 2:]
    return e, features, clip.fps


def design(features, mean, scale):
    return numpy.concatenate([numpy.ones((len(features), 1)), (features - mean) / scale], 1)


def fit(e, features, penalty):
    """Per joint, log E = X w by ridge regression; `penalty` None = the constant alone."""
    mean, scale = features.mean(0), features.std(0) + 1e-6
    x = design(features, mean, scale) if penalty is not None else numpy.ones((len(features), 1))
    ridge = numpy.diag([0.0] + [penalty or 0.0] * (x.shape[1] - 1))
    r = log(e)
    w = numpy.stack([numpy.linalg.solve(x.T @ x + ridge, x.T @ r[:, j]) for j in range(e.shape[1])])
    return w, mean, scale, penalty is not None


def calibrated(e, features, model):
    w, mean, scale, linear = model
    x = design(features, mean, scale) if linear else numpy.ones((len(features), 1))
    return qmul(e, conjugate(exp(numpy.einsum("fk,jkd->fjd", x, w))))


def self_calibrated(e, fps, share=0.25):
    """E less its own mean over the `share` of 1 s windows in which it changes least."""
    r = log(e)
    window = max(2, int(round(fps)))
    count = max(1, len(r) // window)
    change = [numpy.linalg.norm(numpy.diff(r[i * window:(i + 1) * window], axis=0), axis=-1).mean() for i in range(count)]
    quiet = numpy.argsort(change)[:max(1, int(round(share * count)))]
    frames = numpy.concatenate([numpy.arange(i * window, min(len(r), (i + 1) * window)) for i in quiet])
    return qmul(e, conjugate(exp(r[frames].mean(0)[None])))


def auc(positive, negative):
    if not positive or not negative:
        return None
    return float(numpy.mean([(p > n) + 0.5 * (p == n) for p in positive for n in negative]))


def write_report(name, lines, rows):
    """Writes `lines` to `name` beside this script (whole, or not at all) and prints its last table's
    `rows` rows with their header."""
    out = os.path.join(HERE, name)
    with open(out + ".part", "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(out + ".part", out)
    print(f"wrote {out}")
    print("\n".join(lines[-rows - 2:]))


def main():
    path = os.path.join(CV, "cv.json")
    if not os.path.exists(path):
        sys.exit(f"feature_offsets.py: error: {path} not found; run experiments/generalisation/run.sh mirror first")
    with open(path) as f:
        cv = json.load(f)
    ways = ([("as it is", "none")] + [("constant", None)] + [(f"linear, lambda {p:g}", p) for p in LAMBDAS] +
            [("auto: the clip's own quietest quarter", "auto")])
    scores = {name: {"neutral": [], "expressive": [], "auc": []} for name, _ in ways}
    with tempfile.TemporaryDirectory() as work:
        for fold in cv["per_fold"]:
            run = os.path.join(ROOT, fold["run"])
            clips = {c["clip"]: c for c in fold["clips"]}
            data = {s: residual(os.path.join(ROOT, s), run, work) for s in clips}
            print(f"fold {fold['fold']}: {len(clips)} clips split", flush=True)
            for name, penalty in ways:
                neutral, expressive = [], []
                for source, c in clips.items():
                    if not c["calibrated_on"]:
                        continue
                    e, features, fps = data[source]
                    if penalty == "auto":
                        e = self_calibrated(e, fps)
                    elif penalty != "none":
                        e = calibrated(e, features, fit(*data[c["calibrated_on"]][:2], penalty))
                    (expressive if c["expressive"] else neutral).append(filtered_angle(e))
                scores[name]["neutral"] += neutral
                scores[name]["expressive"] += expressive
                if (a := auc(expressive, neutral)) is not None:
                    scores[name]["auc"].append(a)
    lines = [
        "# Calibration by a constant, or by an offset that follows the dynamics features",
        "",
        f"Made by `experiments/generalisation/feature_offsets.py` on {datetime.now(timezone.utc):%Y-%m-%d} from the folds of",
        "`runs/generalisation/mirror-cv` (the shipped recipe): every held-out clip with another neutral clip of its person",
        "to calibrate on (the pairs decouple-train cv uses). Mean E* (degrees) of the neutral ones, and the AUC of",
        "expressive against neutral clips averaged over the folds that hold both, and the mean E* of the expressive ones.",
        "",
        "| calibration | neutral clips | mean E* | expressive clips | mean E* | AUC within folds |",
        "|---|---|---|---|---|---|",
    ]
    for name, _ in ways:
        s = scores[name]
        a = f"{numpy.mean(s['auc']):.3f}" if s["auc"] else "-"
        lines.append(f"| {name} | {len(s['neutral'])} | {numpy.mean(s['neutral']):.2f} | {len(s['expressive'])} | "
                     f"{numpy.mean(s['expressive']):.2f} | {a} |")
    write_report("feature_offsets.md", lines, len(ways))


def bandai():
    """The calibrations above on Bandai's actor with the shipped model (module docstring)."""
    data_dir = os.environ.get("DECOUPLE_DATA_DIR", os.path.join(ROOT, "..", "shared", "mocap"))
    model, config = os.path.join(ROOT, "models", "cmu-neutral-300.dcm"), os.path.join(ROOT, "experiments", "pretrained", "config.yaml")
    neutral = sorted(glob.glob(os.path.join(data_dir, "bandai", "neutral", "*.bvh")))
    expressive = sorted(glob.glob(os.path.join(data_dir, "bandai", "expressive", "*.bvh")))
    walk = [s for s in neutral if os.path.basename(s) == "dataset-1_walk_normal_001.bvh"]
    if not walk or not expressive:
        sys.exit(f"feature_offsets.py: error: no Bandai clips in {data_dir}/bandai (neutral/dataset-1_walk_normal_001.bvh, expressive/)")
    with tempfile.TemporaryDirectory() as work:
        os.makedirs(os.path.join(work, "mapped"))
        data = {}
        for s in neutral + expressive:  # on the model's skeleton, so the features and E line up
            mapped = os.path.join(work, "mapped", os.path.basename(s))
            subprocess.run([BIN, "map", model, s, "-o", mapped], check=True, capture_output=True)
            data[s] = residual(mapped, None, work, model, config)
    speed = slice(0, 6)  # hips_velocity and hips_velocity_average (decouple features' first columns)
    ways = [("constant", None, None), ("hips' velocity, lambda 1000", 1000.0, speed), ("every feature, lambda 1000", 1000.0, None)]
    lines = [
        "# Bandai's actor: calibration by a constant, or by an offset that follows the dynamics features", "",
        f"Made by `experiments/generalisation/feature_offsets.py --bandai` on {datetime.now(timezone.utc):%Y-%m-%d}: the shipped",
        "model on Bandai's 7 neutral and 24 expressive clips, mapped onto its skeleton. Mean E* (degrees, over the model's",
        "joints but the root and hips: those the rig lacks stand at rest in the mapped clip, and every calibration here takes",
        "their constant away) and the AUC of expressive against neutral clips. One walk: every clip calibrated on",
        "`dataset-1_walk_normal_001` (that walk not scored). Several contents: each neutral clip on the six others (walks in",
        "four directions, a run, a dash), each expressive clip on all seven. The last row: each frame's constant is the",
        "takes' constants weighted by how near the frame's hips velocity is to each take's mean (a Gaussian of one standard",
        "deviation, fixed before measuring); from one take it is that take's constant.", "",
        "| calibration | one walk: neutral | expressive | AUC | several contents: neutral | dash, run | expressive | AUC |",
        "|---|---|---|---|---|---|---|---|"]

    def score(sources, target, penalty, columns):
        cut = (lambda f: f[:, columns]) if columns else (lambda f: f)
        fitted = fit(numpy.concatenate([data[s][0] for s in sources]), cut(numpy.concatenate([data[s][1] for s in sources])), penalty)
        return filtered_angle(calibrated(data[target][0], cut(data[target][1]), fitted))

    def nearest(sources, target, columns, width=1.0):
        """Each frame's constant: the takes' constants (mean log E) weighted by a Gaussian of width
        `width` on how far the frame's features are from each take's mean (standardised on the
        takes). With one take it is that take's constant."""
        pooled = numpy.concatenate([data[s][1][:, columns] for s in sources])
        mean, scale = pooled.mean(0), pooled.std(0) + 1e-6
        centres = numpy.stack([((data[s][1][:, columns] - mean) / scale).mean(0) for s in sources])
        constants = numpy.stack([log(data[s][0]).mean(0) for s in sources])  # [takes, joints, 3]
        x = (data[target][1][:, columns] - mean) / scale
        d2 = ((x[:, None, :] - centres[None]) ** 2).sum(-1)  # [frames, takes]
        w = numpy.exp(-0.5 * (d2 - d2.min(1, keepdims=True)) / width**2)
        w /= w.sum(1, keepdims=True)
        return filtered_angle(qmul(data[target][0], conjugate(exp(numpy.einsum("ft,tjd->fjd", w, constants)))))

    def calibrate(sources, target, penalty, columns):
        return nearest(sources, target, columns) if penalty == "nearest" else score(sources, target, penalty, columns)

    ways.append(("the nearest takes' constants by hips' velocity", "nearest", speed))
    for name, penalty, columns in ways:
        one_n = [calibrate(walk, s, penalty, columns) for s in neutral if s != walk[0]]
        one_e = [calibrate(walk, s, penalty, columns) for s in expressive]
        loo = {s: calibrate([n for n in neutral if n != s], s, penalty, columns) for s in neutral}
        all_e = [calibrate(neutral, s, penalty, columns) for s in expressive]
        fast = ", ".join(f"{v:.1f}" for s, v in loo.items() if "_run_" in s or "_dash_" in s)  # sorted: dash first
        lines.append(f"| {name} | {numpy.mean(one_n):.2f} | {numpy.mean(one_e):.2f} | {auc(one_e, one_n):.3f} | "
                     f"{numpy.mean(list(loo.values())):.2f} | {fast} | {numpy.mean(all_e):.2f} | {auc(all_e, list(loo.values())):.3f} |")
    write_report("feature_offsets_bandai.md", lines, len(ways))


if __name__ == "__main__":
    bandai() if sys.argv[1:] == ["--bandai"] else main()
