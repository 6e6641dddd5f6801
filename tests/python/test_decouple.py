"""The Python module `decouple` against the command line: every function gives the CLI's result bit
for bit on the same input, a live session runs 10,000 pushes without growing, and bad input raises
ValueError or OSError with the CLI's one-line message, never a crash.

Run by ctest (python.pytest) with PYTHONPATH=build/python, DECOUPLE_BIN=build/bin/decouple,
DECOUPLE_SOURCE_DIR and DECOUPLE_DEFAULT_DATA_DIR (the configured real clips; DECOUPLE_DATA_DIR in
the environment comes first; without clips those tests are skipped unless DECOUPLE_REQUIRE_DATA is
set)."""

import os
import subprocess
import threading
import time
import warnings

import numpy as np
import pytest

import decouple

SOURCE = os.environ.get("DECOUPLE_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
BIN = os.environ.get("DECOUPLE_BIN", os.path.join(SOURCE, "build", "bin", "decouple"))
# The real clips: $DECOUPLE_DATA_DIR, else the folder CMake was configured with (as the C++ tests).
DATA = (os.environ.get("DECOUPLE_DATA_DIR") or os.environ.get("DECOUPLE_DEFAULT_DATA_DIR")
        or os.path.join(SOURCE, "..", "shared", "mocap"))
MODEL = os.path.join(SOURCE, "models", "cmu-neutral-300.dcm")


def data(path):
    full = os.path.join(DATA, path)
    if not os.path.exists(full):
        if os.environ.get("DECOUPLE_REQUIRE_DATA"):
            pytest.fail(f"DECOUPLE_REQUIRE_DATA is set but {full} is missing")
        pytest.skip(f"no real clips: {full}")
    return full


def cli(*args):
    subprocess.run([BIN, *args], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def same_file(a, b):
    with open(a, "rb") as fa, open(b, "rb") as fb:
        return fa.read() == fb.read()


@pytest.fixture(scope="module")
def model():
    return decouple.load_model(MODEL)


def test_model_and_clip_arrays(model):
    assert model.precision == "float32"
    assert len(model.checksum) == 16
    assert model.joint_names[0] == "Hips" and model.parents[0] == -1
    clip = decouple.read_clip(data("neutral/02_01.bvh"))
    r = clip.rotations
    assert r.shape == (clip.frames, len(clip.joint_names), 4)
    assert np.allclose(np.linalg.norm(r, axis=2), 1.0)
    assert clip.translations.shape == (clip.frames, 1, 3)
    assert np.array_equal(clip.root_positions, clip.translations[:, 0, :])
    # Made from its own arrays, the clip holds the same motion.
    again = decouple.Clip.from_arrays(clip.joint_names, clip.parents, clip.offsets, r, clip.root_positions, clip.fps)
    assert np.array_equal(again.rotations, r)
    assert np.array_equal(again.root_positions, clip.root_positions)
    assert np.array_equal(again.offsets, clip.offsets) and again.parents == clip.parents
    assert np.isnan(again.end_sites).all()  # none given


def test_a_clip_made_with_its_end_sites_splits_as_its_file():
    # The head's end site is where the features read the top of the head: without it the split
    # differs, with it the rebuilt clip is the file's clip.
    clip = decouple.read_clip(data("neutral/02_01.bvh"))
    ends = clip.end_sites
    assert np.isfinite(ends).all(axis=1).sum() == 7 and np.isnan(ends[0]).all()  # toes, head, fingers, thumbs
    again = decouple.Clip.from_arrays(clip.joint_names, clip.parents, clip.offsets, clip.rotations, clip.root_positions, clip.fps,
                                      end_sites=ends)
    assert np.array_equal(again.end_sites, ends, equal_nan=True)
    model = decouple.load_model(MODEL)
    assert np.array_equal(model.split(again).expression.rotations, model.split(clip).expression.rotations)
    # A rig with position channels on every joint (Bandai's) rebuilt with them.
    bandai = decouple.read_clip(data("bandai/expressive/dataset-1_walk_angry_001.bvh"))
    rebuilt = decouple.Clip.from_arrays(bandai.joint_names, bandai.parents, bandai.offsets, bandai.rotations, bandai.root_positions,
                                        bandai.fps, end_sites=bandai.end_sites, joint_positions=bandai.joint_positions)
    assert np.array_equal(rebuilt.joint_positions, bandai.joint_positions)
    assert np.array_equal(model.split(rebuilt).mechanics.rotations, model.split(bandai).mechanics.rotations)
    with pytest.raises(ValueError, match="end site of joint 0"):
        bad = ends.copy()
        bad[0] = (1.0, np.nan, 0.0)
        decouple.Clip.from_arrays(clip.joint_names, clip.parents, clip.offsets, clip.rotations, clip.root_positions, clip.fps,
                                  end_sites=bad)


def test_amc_reads_as_the_cli_converts(tmp_path):
    amc = data("asf-amc/02/02_01.amc")
    clip = decouple.read_clip(amc)
    decouple.write_bvh(clip, str(tmp_path / "py.bvh"))
    cli("convert", amc, "-o", str(tmp_path / "cli.bvh"))
    assert same_file(tmp_path / "py.bvh", tmp_path / "cli.bvh")


@pytest.mark.parametrize("clip_path", ["expressive/05_02.bvh", "other-rigs/mixamo/Gangnam-Style.bvh"])
def test_split_equals_the_cli(model, tmp_path, clip_path):
    path = data(clip_path)
    layers = model.split(decouple.read_clip(path))
    cli("split", MODEL, path, "--in-memory", "--additive", "--out", str(tmp_path / "cli"))
    for name in ("mechanics", "expression", "network", "additive"):
        decouple.write_bvh(getattr(layers, name), str(tmp_path / f"{name}.bvh"))
        cli_name = "expression.additive" if name == "additive" else name
        assert same_file(tmp_path / f"{name}.bvh", tmp_path / "cli" / f"{cli_name}.bvh"), name
    assert layers.activity.shape == (layers.mechanics.frames, len(model.joint_names))


def test_finger_posture_equals_the_cli(model, tmp_path):
    path = data("neutral/06_01.bvh")
    clip = decouple.read_clip(path)
    layers = model.split(clip)  # the default: the fingers' posture from the take, as the CLI's
    assert np.array_equal(np.asarray(layers.expression.rotations),
                          np.asarray(model.split(clip, finger_posture="take").expression.rotations))
    predicted = model.split(clip, finger_posture="model")
    cli("split", MODEL, path, "--finger-posture", "model", "--out", str(tmp_path / "cli"))
    decouple.write_bvh(predicted.expression, str(tmp_path / "expression.bvh"))
    assert same_file(tmp_path / "expression.bvh", tmp_path / "cli" / "expression.bvh")
    assert not np.array_equal(np.asarray(predicted.expression.rotations), np.asarray(layers.expression.rotations))
    decouple.write_bvh(model.modulate(clip, 0.5, finger_posture="model"), str(tmp_path / "py.bvh"))
    cli("modulate", MODEL, path, "--gain", "0.5", "--finger-posture", "model", "-o", str(tmp_path / "cli.bvh"))
    assert same_file(tmp_path / "py.bvh", tmp_path / "cli.bvh")
    with pytest.raises(ValueError, match="finger_posture: error: must be 'model' or 'take'"):
        model.split(clip, finger_posture="hands")
    with pytest.raises(ValueError, match="finger_posture: error: must be 'model' or 'take'"):
        model.live(clip, finger_posture="hands")


def test_edits_equal_the_cli(model, tmp_path):
    a, b = data("neutral/02_01.bvh"), data("expressive/05_02.bvh")
    ca, cb = decouple.read_clip(a), decouple.read_clip(b)
    cases = [
        (model.modulate(cb, "arms=1.5,head=0.5"), ["modulate", MODEL, b, "--gain", "arms=1.5,head=0.5"]),
        (model.modulate(cb, 0.5, joints="left_arm"), ["modulate", MODEL, b, "--gain", "0.5", "--joints", "left_arm"]),
        (model.mix(ca, [(cb, 0.7), (ca, 0.3)]), ["mix", MODEL, "--mechanics", a, "--expression", b + ":0.7", "--expression", a + ":0.3"]),
        (model.mix(ca, cb, length="loop", gain="arms=2"), ["mix", MODEL, "--mechanics", a, "--expression", b, "--length", "loop", "--gain", "arms=2"]),
        (model.blend(ca, cb, (1, 2), (2, 2.5)), ["blend", MODEL, a, b, "--mechanics-window", "1:2", "--expression-window", "2:2.5"]),
        (model.blend(ca, cb, (1, 2), naive=True), ["blend", MODEL, a, b, "--mechanics-window", "1:2", "--naive"]),
    ]
    for k, (clip, args) in enumerate(cases):
        decouple.write_bvh(clip, str(tmp_path / f"py{k}.bvh"))
        cli(*args, "-o", str(tmp_path / f"cli{k}.bvh"))
        assert same_file(tmp_path / f"py{k}.bvh", tmp_path / f"cli{k}.bvh"), args[0]


def test_map_and_calibrate_equal_the_cli(model, tmp_path):
    rig = data("other-rigs/mixamo/Gangnam-Style.bvh")
    decouple.write_bvh(model.map(decouple.read_clip(rig)), str(tmp_path / "py.bvh"))
    cli("map", MODEL, rig, "-o", str(tmp_path / "cli.bvh"))
    assert same_file(tmp_path / "py.bvh", tmp_path / "cli.bvh")
    walks = [data("bandai/neutral/dataset-1_walk_normal_001.bvh"), data("bandai/neutral/dataset-1_walk_normal_002.bvh")]
    result = model.calibrate([decouple.read_clip(w) for w in walks], output=str(tmp_path / "py.yaml"))
    cli("calibrate", MODEL, *walks, "-o", str(tmp_path / "cli.yaml"))
    assert same_file(tmp_path / "py.yaml", tmp_path / "cli.yaml")
    assert result["joints"]["RightForeArm"]["offset_deg"] > 10
    assert [t["left_out"] for t in result["takes"]] == [[], []]
    assert result["follows_motion"] and all(0.5 < t["speed"] < 1.5 for t in result["takes"])  # two walks
    bd = data("hdm05/bd/HDM_bd_jogLeftCircle4StepsRstart_001_120.amc")
    flipped = model.calibrate([decouple.read_clip(bd, asf=data("hdm05/bd/HDM_bd.asf"))])
    assert flipped["takes"][0]["left_out"] == ["LeftHand"]  # half a turn off for the whole take
    assert flipped["joints"]["LeftHand"]["offset_deg"] == 0
    dance = data("bandai/expressive/dataset-1_dance-short_normal_001.bvh")
    assert model.calibrate([decouple.read_clip(dance)])["not_neutral"] == [dance]  # too active, even alone
    # The calibration serves the person's other takes as the CLI's --actor does.
    other = data("bandai/neutral/dataset-1_walk-left_normal_001.bvh")
    decouple.write_bvh(model.split(decouple.read_clip(other), actor=str(tmp_path / "py.yaml")).expression, str(tmp_path / "e.bvh"))
    cli("split", MODEL, other, "--actor", str(tmp_path / "cli.yaml"), "--out", str(tmp_path / "split"))
    assert same_file(tmp_path / "e.bvh", tmp_path / "split" / "expression.bvh")


def test_adapt_equals_the_cli(model, tmp_path):
    # A person's model: the same bytes as decouple adapt, splits as the CLI does with it, and the
    # warnings of the CLI as UserWarnings.
    walk, other = data("bandai/neutral/dataset-1_walk_normal_001.bvh"), data("bandai/neutral/dataset-1_walk-left_normal_001.bvh")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        person = model.adapt([decouple.read_clip(walk)], output=str(tmp_path / "py.dcm"))
    cli("adapt", MODEL, walk, "-o", str(tmp_path / "cli.dcm"))
    assert same_file(tmp_path / "py.dcm", tmp_path / "cli.dcm")
    decouple.write_bvh(person.split(decouple.read_clip(other)).expression, str(tmp_path / "e.bvh"))
    cli("split", str(tmp_path / "cli.dcm"), other, "--out", str(tmp_path / "split"))
    assert same_file(tmp_path / "e.bvh", tmp_path / "split" / "expression.bvh")
    # Its takes' speed is kept: a split or a live session of the person's dash says it moves unlike them.
    assert len(person.adaptation_speeds) == 1 and 0.5 < person.adaptation_speeds[0] < 1.5 and model.adaptation_speeds == []
    dash = decouple.read_clip(data("bandai/neutral/dataset-1_dash_normal_001.bvh"))
    with pytest.warns(UserWarning, match="unlike every take the model was adapted to"):
        person.split(dash)
    live = person.live(dash)
    for f in range(dash.rotations.shape[0]):
        live.push(dash.rotations[f], dash.translations[f])
    with pytest.warns(UserWarning, match="the live session moves at .* unlike every take the model was adapted to"):
        live.finish()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        person.split(decouple.read_clip(other))  # another walk: no warning
    held = model.adapt([decouple.read_clip(walk)], strength=1e6)  # the weights held as trained: near the model's split
    assert person.joint_names == model.joint_names == held.joint_names
    dance = data("bandai/expressive/dataset-1_dance-short_normal_001.bvh")
    with pytest.warns(UserWarning, match="dance-short_normal_001.bvh does not look neutral"):
        model.adapt([decouple.read_clip(dance)])
    with pytest.raises(ValueError, match="the adaptation strength must be a finite number above 0"):
        model.adapt([decouple.read_clip(walk)], strength=0)


def test_each_clip_of_a_mix_or_blend_carries_its_own_performer(model, tmp_path):
    # decouple.Source: one expression clip of a mix with its own calibration, model and joint map.
    a, b = data("neutral/02_01.bvh"), data("bandai/neutral/dataset-1_walk-left_normal_001.bvh")
    walk = data("bandai/neutral/dataset-1_walk_normal_001.bvh")
    ca, cb = decouple.read_clip(a), decouple.read_clip(b)
    cli("calibrate", MODEL, walk, "-o", str(tmp_path / "bandai.yaml"))
    actor = str(tmp_path / "bandai.yaml")
    # Its actor is --expression-actor's, for that clip alone.
    decouple.write_bvh(model.mix(ca, decouple.Source(cb, actor=actor)), str(tmp_path / "py.bvh"))
    cli("mix", MODEL, "--mechanics", a, "--expression", b, "--expression-actor", actor, "-o", str(tmp_path / "cli.bvh"))
    assert same_file(tmp_path / "py.bvh", tmp_path / "cli.bvh")
    # Beside a clip of another rig, which expression_actor would calibrate too (and refuse: another rig).
    with pytest.raises(ValueError, match="was made for another rig"):
        model.mix(ca, [(cb, 0.5), (ca, 0.5)], expression_actor=actor)
    alone = model.mix(ca, decouple.Source(cb, actor=actor)).rotations
    assert np.array_equal(model.mix(ca, [decouple.Source(cb, 1.0, actor=actor), (ca, 0.0)]).rotations, alone)
    # The command line's form: --expression-actor once per --expression, in order.
    decouple.write_bvh(model.mix(ca, [decouple.Source(cb, 0.5, actor=actor), (ca, 0.5)]), str(tmp_path / "py2.bvh"))
    cli("mix", MODEL, "--mechanics", a, "--expression", b + ":0.5", "--expression", a + ":0.5", "--expression-actor", actor,
        "--expression-actor", "none", "-o", str(tmp_path / "cli2.bvh"))
    assert same_file(tmp_path / "py2.bvh", tmp_path / "cli2.bvh")
    # Its model: the person's, which moves the expression (--expression-model); the mix's own model
    # gives the plain mix.
    person = model.adapt([decouple.read_clip(walk)], output=str(tmp_path / "person.dcm"))
    plain, own = model.mix(ca, cb).rotations, model.mix(ca, decouple.Source(cb, model=person))
    assert np.array_equal(model.mix(ca, decouple.Source(cb, model=model)).rotations, plain)
    assert np.abs(own.rotations - plain).max() > 1e-3
    decouple.write_bvh(own, str(tmp_path / "py3.bvh"))
    cli("mix", MODEL, "--mechanics", a, "--expression", b, "--expression-model", str(tmp_path / "person.dcm"), "-o", str(tmp_path / "cli3.bvh"))
    assert same_file(tmp_path / "py3.bvh", tmp_path / "cli3.bvh")
    # Its joint map, for its own rig: two Mixamo exports with other name prefixes (mixamorig7:, mixamorig:).
    gangnam, circle = data("other-rigs/mixamo/Gangnam-Style.bvh"), data("other-rigs/mixamo/Walk-In-Circle.bvh")
    cli("map", MODEL, gangnam, "--save-map", str(tmp_path / "map.yaml"))  # the mapping found, saved
    cg, cc = decouple.read_clip(gangnam), decouple.read_clip(circle)
    saved = str(tmp_path / "map.yaml")
    with pytest.raises(ValueError, match="not a joint of the clip's rig"):
        model.mix(cc, cg, joint_map=saved)  # the mix's joint map is the mechanics clip's too
    mixed = model.mix(cc, decouple.Source(cg, joint_map=saved))
    assert np.array_equal(mixed.rotations, model.mix(cc, cg).rotations)
    decouple.write_bvh(mixed, str(tmp_path / "py4.bvh"))
    cli("mix", MODEL, "--mechanics", circle, "--expression", gangnam, "--expression-joint-map", saved, "-o", str(tmp_path / "cli4.bvh"))
    assert same_file(tmp_path / "py4.bvh", tmp_path / "cli4.bvh")
    # blend's B likewise: model_b and joint_map_b, as --model-b and --joint-map-b.
    # (A calibration belongs to the model it was made with: actor_b with model_b is one made with model_b.)
    theirs = model.blend(ca, cb, (1, 2), (2, 2.5), model_b=person)
    assert np.abs(theirs.rotations - model.blend(ca, cb, (1, 2), (2, 2.5)).rotations).max() > 1e-3
    decouple.write_bvh(theirs, str(tmp_path / "py5.bvh"))
    cli("blend", MODEL, a, b, "--mechanics-window", "1:2", "--expression-window", "2:2.5",
        "--model-b", str(tmp_path / "person.dcm"), "-o", str(tmp_path / "cli5.bvh"))
    assert same_file(tmp_path / "py5.bvh", tmp_path / "cli5.bvh")
    decouple.write_bvh(model.blend(cc, cg, (1, 2), (2, 2.5), joint_map_b=saved), str(tmp_path / "py6.bvh"))
    cli("blend", MODEL, circle, gangnam, "--mechanics-window", "1:2", "--expression-window", "2:2.5", "--joint-map-b", saved,
        "-o", str(tmp_path / "cli6.bvh"))
    assert same_file(tmp_path / "py6.bvh", tmp_path / "cli6.bvh")
    with pytest.raises(TypeError, match="model must be a decouple.Model or None"):
        decouple.Source(cb, model="person.dcm")
    with pytest.raises(ValueError, match="weights sum to 0.9, not 1"):
        model.mix(ca, [decouple.Source(cb, 0.4), (ca, 0.5)])
    with pytest.raises(ValueError, match="weights sum to 0.5, not 1"):
        model.mix(ca, decouple.Source(cb, 0.5))  # alone too, as a lone --expression b.bvh:0.5


def test_features_equal_the_cli_on_another_rig(model, tmp_path):
    dash = data("bandai/neutral/dataset-1_dash_normal_001.bvh")
    f = model.features(decouple.read_clip(dash))
    assert f.shape == (20, len(model.feature_names)) and f.dtype == np.float32
    cli("features", dash, "--model", MODEL, "--csv", str(tmp_path / "f.csv"))
    columns = np.loadtxt(tmp_path / "f.csv", delimiter=",", skiprows=1)[:, 2:2 + f.shape[1]]  # after frame, time_s
    assert np.allclose(columns, f, rtol=1e-6, atol=1e-6)  # the CSV's 7 significant digits
    # A dash: the hips' mean velocity (per actor height) is about 3 heights a second.
    assert 2.5 < np.linalg.norm(f[-1, 3:6]) < 3.5


def test_a_split_unlike_every_calibration_take_warns(model, tmp_path):
    # Subject 16's run split with a calibration from its walk: a UserWarning naming the clip, as the
    # CLI's warning line; its other walk splits without one.
    walk, run, other_walk = data("neutral/16_15.bvh"), data("neutral/16_45.bvh"), data("neutral/16_21.bvh")
    actor = str(tmp_path / "walk.yaml")
    assert 0.5 < model.calibrate([decouple.read_clip(walk)], output=actor)["takes"][0]["speed"] < 1.0
    with pytest.warns(UserWarning, match=r"16_45.bvh moves at [0-9.]+ actor heights a second, unlike every take"):
        model.split(decouple.read_clip(run), actor=actor)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        model.split(decouple.read_clip(other_walk), actor=actor)
    # A live session says it when it finishes, as decouple stream does.
    clip = decouple.read_clip(run)
    session = model.live(clip, actor=actor)
    for f in range(clip.frames):
        session.push(clip.rotations[f], clip.translations[f])
    with pytest.warns(UserWarning, match=r"the live session moves at [0-9.]+ actor heights a second, unlike every take"):
        session.finish()


def test_live_equals_the_stream(model, tmp_path):
    path = data("neutral/02_01.bvh")
    clip = decouple.read_clip(path)
    session = model.live(clip, latency=0.1)
    frames = []
    for f in range(clip.frames):
        out = session.push(clip.rotations[f], clip.translations[f])
        if out is not None:
            frames.append(out)
    frames += session.finish()
    assert [f["index"] for f in frames] == list(range(clip.frames))
    mechanics = np.stack([f["mechanics"] for f in frames])
    decouple.write_bvh(decouple.Clip.from_arrays(clip.joint_names, clip.parents, clip.offsets, mechanics, clip.root_positions, clip.fps),
                       str(tmp_path / "py.bvh"))
    with open(path, "rb") as stdin, open(tmp_path / "cli.bvh", "wb") as stdout:
        subprocess.run([BIN, "stream", MODEL, "--latency", "0.1"], stdin=stdin, stdout=stdout, stderr=subprocess.DEVNULL, check=True)
    py = decouple.read_clip(str(tmp_path / "py.bvh")).rotations
    stream = decouple.read_clip(str(tmp_path / "cli.bvh")).rotations
    # The same numbers, through the files' 6 decimals of Euler angles.
    dots = np.abs(np.sum(py * stream, axis=2))
    assert np.degrees(2 * np.arccos(np.clip(dots, -1, 1))).max() < 1e-3


def resident_kb():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


def test_ten_thousand_pushes_do_not_grow(model):
    clip = decouple.read_clip(data("neutral/02_01.bvh"))
    session = model.live(clip)
    rotations, translations = clip.rotations, clip.translations
    for f in range(1000):
        session.push(rotations[f % clip.frames], translations[f % clip.frames])
    before = resident_kb()
    for f in range(10000):
        out = session.push(rotations[f % clip.frames], translations[f % clip.frames])
        assert out is not None and out["index"] == 1000 + f
    assert resident_kb() - before < 2048  # kB: a leak of 200 bytes a push would show


def test_bad_input_raises(model, tmp_path):
    clip = decouple.read_clip(data("neutral/02_01.bvh"))
    with pytest.raises(OSError, match="no.such.bvh: error: cannot open"):
        decouple.read_clip("/no/such.bvh")
    with pytest.raises(OSError):
        decouple.load_model("/no/such.dcm")
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n  OFSET 0 0 0\n}\n")
    with pytest.raises(ValueError, match=r"bad.bvh:4: error"):
        decouple.read_clip(str(bad))
    with pytest.raises(ValueError, match="asf and fps are for .amc clips"):
        decouple.read_clip(data("neutral/02_01.bvh"), fps=30)
    with pytest.raises(ValueError, match="precision"):
        decouple.load_model(MODEL, precision="float8")
    with pytest.raises(ValueError, match="--gain"):
        model.modulate(clip, 9)
    with pytest.raises(ValueError, match="weights sum to 0.9"):
        model.mix(clip, [(clip, 0.5), (clip, 0.4)])
    with pytest.raises(ValueError, match="expression_window"):
        model.blend(clip, clip, (1, 2))
    with pytest.raises(OSError, match="actor.yaml: error: cannot open"):
        model.split(clip, actor=str(tmp_path / "actor.yaml"))
    with pytest.raises(ValueError, match="rotations must be"):
        decouple.Clip.from_arrays(clip.joint_names, clip.parents, clip.offsets, np.zeros((3, 2, 4)), np.zeros((3, 3)), 30)
    with pytest.raises(ValueError, match="not a unit quaternion"):
        decouple.Clip.from_arrays(clip.joint_names, clip.parents, clip.offsets, np.zeros((3, len(clip.parents), 4)), np.zeros((3, 3)), 30)
    session = model.live(clip)
    with pytest.raises(ValueError, match="push: rotations must be"):
        session.push(np.zeros((2, 4)), np.zeros((1, 3)))
    nan = np.array(clip.translations[0])
    nan[0, 0] = np.nan
    with pytest.raises(ValueError, match="not finite"):
        session.push(clip.rotations[0], nan)


def test_long_work_releases_the_gil(model):
    clip = decouple.read_clip(data("expressive/05_02.bvh"))
    model.split(clip)  # warm
    stamps = []
    done = threading.Event()

    def tick():
        while not done.is_set():
            stamps.append(time.perf_counter())
            time.sleep(0)  # hands the GIL back at once

    t = threading.Thread(target=tick)
    t.start()
    ratios = []
    for _ in range(5):
        start = time.perf_counter()
        model.split(clip)
        end = time.perf_counter()
        inside = [start] + [s for s in stamps if start < s < end] + [end]
        ratios.append(max(later - earlier for earlier, later in zip(inside, inside[1:])) / (end - start))
    done.set()
    t.join()
    # Python ran all through the splits: the longest stretch of a call without a tick is a small
    # part of the call (median over the calls, as a busy machine may pause the ticker; measured
    # about 0.05). A split that kept the GIL leaves no tick in it at all (1.0).
    ratio = sorted(ratios)[len(ratios) // 2]
    assert ratio < 0.5, f"no Python ran for {ratio:.0%} of a split"


def test_body_parts_name_the_rigs_joints():
    model = decouple.load_model(MODEL)
    parts = model.body_parts(decouple.read_clip(data("neutral/02_01.bvh")))
    assert list(parts) == ["legs", "left_leg", "right_leg", "spine", "head", "arms", "left_arm", "right_arm", "hands"]
    assert "LeftUpLeg" in parts["left_leg"] and "LeftUpLeg" in parts["legs"] and "RightUpLeg" not in parts["left_leg"]
    assert "LeftHand" in parts["hands"] and "Head" in parts["head"] and "Hips" not in sum(parts.values(), [])
    assert model.split(decouple.read_clip(data("neutral/02_01.bvh"))).body_parts == parts  # the split's own mapping
    # On another rig the parts hold that rig's names.
    other = model.body_parts(decouple.read_clip(data("bandai/neutral/dataset-1_walk-back_normal_001.bvh")))
    assert model.split(decouple.read_clip(data("bandai/neutral/dataset-1_walk-back_normal_001.bvh"))).body_parts == other
    assert other["left_arm"] and all(name in decouple.read_clip(data("bandai/neutral/dataset-1_walk-back_normal_001.bvh")).joint_names
                                     for name in other["left_arm"])
