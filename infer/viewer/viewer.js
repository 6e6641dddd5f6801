// Plays the BVH clips and .glb animations the server lists (/clips.json) side by side, in sync: one clock for all,
// play/pause, a scrubber, speed, and a label per clip. A clip listed with an activity file (split's
// expression.activity.csv: A per frame and joint) has a ball on each of its joints coloured by A at
// the current frame, with a legend. window.viewer exposes the state for tests.
import * as THREE from 'three';
import { BVHLoader } from 'three/addons/loaders/BVHLoader.js';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import * as SkeletonUtils from 'three/addons/utils/SkeletonUtils.js';

const colours = [0x2a70bf, 0xd95f00, 0x29a04c, 0x9467bd, 0xd62728];
const view = document.getElementById('view');
const width = window.innerWidth, height = Math.max(300, window.innerHeight - 80);
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setSize(width, height);
renderer.setClearColor(0xffffff);
view.appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.add(new THREE.GridHelper(2000, 40, 0xcccccc, 0xe0e0e0));
// Light for the meshes of glTF characters (skeletons are lines and need none).
scene.add(new THREE.HemisphereLight(0xffffff, 0x888888, 1.2));
const sun = new THREE.DirectionalLight(0xffffff, 0.8);
sun.position.set(300, 600, 400);
scene.add(sun);

const state = { ready: false, clips: [], time: 0, duration: 0, playing: true, speed: 1, error: null };
window.viewer = state;

// The activity colour map, the same viridis stops as the activity.png split writes
// (infer/render/activity_map.cpp).
const viridis = [[0.267, 0.005, 0.329], [0.275, 0.194, 0.496], [0.213, 0.359, 0.552], [0.153, 0.498, 0.558],
                 [0.122, 0.633, 0.530], [0.288, 0.761, 0.432], [0.626, 0.854, 0.223], [0.993, 0.906, 0.144]];
function activityColour(a) {
  const x = Math.min(1, Math.max(0, Number.isFinite(a) ? a : 0)) * 7, i = Math.min(6, Math.floor(x)), t = x - i;
  return new THREE.Color(...viridis[i].map((v, c) => v + t * (viridis[i + 1][c] - v)));
}

// "time_s,Joint,..." then a row per frame: the frame time and, per joint, its A.
function parseActivity(text) {
  const lines = text.trim().split('\n');
  const joints = lines[0].split(',').slice(1);
  const rows = lines.slice(1).map((l) => l.split(',').slice(1).map(Number));
  const frameTime = rows.length > 1 ? Number(lines[2].split(',')[0]) - Number(lines[1].split(',')[0]) : 1;
  return { joints, rows, frameTime };
}

function colourJoints(c) {
  if (!c.activity) return;
  const frame = Math.min(c.activity.rows.length - 1, Math.max(0, Math.round(state.time / c.activity.frameTime)));
  c.balls.forEach((ball) => ball.material.color.copy(activityColour(c.activity.rows[frame][ball.userData.column])));
}
// The largest distance (clip units) between the joints of two clips, by joint name, each in its own
// clip's coordinates at the current time (for tests: the composed layers against the original).
state.jointDistance = (a, b) => {
  const ca = state.clips.find((c) => c.name === a), cb = state.clips.find((c) => c.name === b);
  if (!ca || !cb) return null;
  const p = new THREE.Vector3(), q = new THREE.Vector3();
  let worst = 0;
  const named = (bones, name) => bones.filter((o) => o.name === name);
  for (const bone of ca.bones) {
    const other = named(cb.bones, bone.name);
    if (other.length !== 1 || named(ca.bones, bone.name).length !== 1) continue;  // End Sites share a name
    bone.getWorldPosition(p).sub(ca.group.position);
    other[0].getWorldPosition(q).sub(cb.group.position);
    worst = Math.max(worst, p.distanceTo(q));
  }
  return worst;
};
// The colour of clip `index`'s joint `name` now, as #rrggbb (for tests).
state.jointColour = (index, name) => {
  const ball = state.clips[index].balls.find((b) => b.userData.joint === name);
  return ball ? '#' + ball.material.color.getHexString() : null;
};

const hips = new THREE.Vector3();
function setTime(t) {
  state.time = state.duration > 0 ? ((t % state.duration) + state.duration) % state.duration : 0;
  for (const c of state.clips) {
    c.mixer.setTime(Math.min(state.time, c.duration - 1e-6));
    // Follow the hips over the floor so a walking clip stays in its place beside the others.
    c.group.updateMatrixWorld(true);
    c.root.getWorldPosition(hips).sub(c.group.position);
    c.group.position.set(c.slot - hips.x, 0, -hips.z);
    colourJoints(c);
  }
  document.getElementById('scrub').value = state.duration > 0 ? state.time / state.duration : 0;
  document.getElementById('time').textContent = state.time.toFixed(2) + ' s';
  renderer.render(scene, camera);
}
state.setTime = setTime;

// Centimetres per file unit for a body `height` units tall: the common unit (mm, cm, m, inch,
// foot) that makes it closest to 1.7 m, as the skeleton mapping guesses a rig's units
// (exporters differ: Blender writes a BVH's centimetres as glTF metres).
function centimetresPerUnit(height) {
  let best = 100, miss = Infinity;
  for (const cm of [0.1, 1, 100, 2.54, 30.48]) {
    const m = Math.abs(Math.log((height * cm) / 170));
    if (height > 0 && m < miss) { miss = m; best = cm; }
  }
  return best;
}

// One animation of a .glb (a skinned character or a skeleton): a copy of its scene per animation,
// scaled to the viewer's centimetres (the file's own units when Decouple wrote it, else guessed
// from the body's height at rest).
const gltfFiles = new Map();
async function loadGltf(entry) {
  if (!gltfFiles.has(entry.url)) gltfFiles.set(entry.url, new GLTFLoader().loadAsync(entry.url));
  const gltf = await gltfFiles.get(entry.url);
  const model = SkeletonUtils.clone(gltf.scene);
  const clip = gltf.animations[entry.animation];
  const bones = [];
  model.traverse((o) => { if (o.isBone) bones.push(o); });
  const root = bones.find((b) => !b.parent || !b.parent.isBone) || model;
  const ours = root.userData && root.userData.decouple;
  const group = new THREE.Group();
  group.add(model);
  let scale = ours && ours.units_per_metre ? ours.units_per_metre : 0;
  if (!scale) {
    group.updateMatrixWorld(true);
    const box = new THREE.Box3();
    for (const b of bones) box.expandByPoint(b.getWorldPosition(new THREE.Vector3()));
    scale = centimetresPerUnit(box.max.y - box.min.y);
  }
  group.scale.setScalar(scale);
  return { group, root, bones, clip, mixerRoot: model };
}

let camera;
async function load() {
  const list = await (await fetch('/clips.json')).json();
  const loader = new BVHLoader();
  const spacing = 150;  // cm between skeletons
  let tallest = 100;
  for (let i = 0; i < list.length; ++i) {
    let root, group, bones, animation, mixerRoot;
    if (list[i].gltf) {
      ({ group, root, bones, clip: animation, mixerRoot } = await loadGltf(list[i]));
    } else {
      const bvh = loader.parse(await (await fetch(list[i].url)).text());
      root = bvh.skeleton.bones[0];
      bones = bvh.skeleton.bones;
      animation = bvh.clip;
      mixerRoot = root;
      group = new THREE.Group();
      group.add(root);
    }
    const helper = new THREE.SkeletonHelper(list[i].gltf ? group : root);
    helper.material.linewidth = 3;
    helper.material.color = new THREE.Color(colours[i % colours.length]);
    helper.material.vertexColors = false;
    helper.material.depthTest = false;  // drawn over a character's mesh
    scene.add(group, helper);
    const mixer = new THREE.AnimationMixer(mixerRoot);
    mixer.clipAction(animation).play();
    mixer.setTime(0);
    group.updateMatrixWorld(true);
    tallest = Math.max(tallest, root.getWorldPosition(new THREE.Vector3()).y * 2);
    const clip = { name: list[i].name, mixer, duration: animation.duration, group, root, slot: i * spacing, balls: [], activity: null,
                   bones };
    if (list[i].activity) {
      clip.activity = parseActivity(await (await fetch(list[i].activity)).text());
      // 3.2 cm whatever the clip's units (a glTF character's group is scaled to centimetres).
      const ballShape = new THREE.SphereGeometry(3.2 / group.scale.x, 12, 8);
      clip.activity.joints.forEach((name, column) => {
        const bone = bones.find((b) => b.name === name);
        if (!bone) return;
        const ball = new THREE.Mesh(ballShape, new THREE.MeshBasicMaterial({ color: activityColour(0) }));
        ball.userData = { joint: name, column };
        bone.add(ball);
        clip.balls.push(ball);
      });
      document.getElementById('legend').style.display = 'flex';
    }
    state.clips.push(clip);
    state.duration = Math.max(state.duration, animation.duration);
    const label = document.createElement('span');
    label.textContent = list[i].name;
    label.style.color = '#' + colours[i % colours.length].toString(16).padStart(6, '0');
    document.getElementById('labels').appendChild(label);
  }
  // Engine-style layering, live: mechanics.bvh as the base action and expression.additive.bvh
  // (split --additive) on top with three.js's additive blend mode (base * D per joint), which
  // gives back the original clip.
  const base = list.find((c) => c.name === 'mechanics.bvh'), additive = list.find((c) => c.name === 'expression.additive.bvh');
  if (base && additive) {
    const b = loader.parse(await (await fetch(base.url)).text());
    const d = loader.parse(await (await fetch(additive.url)).text());
    // The layer's position channels hold the translation to add; BVHLoader adds each joint's
    // OFFSET to them, which a layer must not add twice.
    for (const track of d.clip.tracks) {
      if (!track.name.endsWith('.position')) continue;
      const bone = d.skeleton.bones.find((o) => o.name === track.name.slice(0, -'.position'.length));
      for (let k = 0; k < track.values.length; k += 3) {
        track.values[k] -= bone.position.x;
        track.values[k + 1] -= bone.position.y;
        track.values[k + 2] -= bone.position.z;
      }
    }
    const root = b.skeleton.bones[0];
    const group = new THREE.Group();
    group.add(root);
    const helper = new THREE.SkeletonHelper(root);
    helper.material.linewidth = 3;
    helper.material.color = new THREE.Color(0x222222);
    scene.add(group, helper);
    const mixer = new THREE.AnimationMixer(root);
    mixer.clipAction(b.clip).play();
    const layer = mixer.clipAction(d.clip);
    layer.blendMode = THREE.AdditiveAnimationBlendMode;
    layer.play();
    const i = state.clips.length;
    state.clips.push({ name: 'mechanics.bvh + expression.additive.bvh', mixer, duration: b.clip.duration, group, root,
                       slot: i * spacing, balls: [], activity: null, bones: b.skeleton.bones });
    const label = document.createElement('span');
    label.textContent = 'B\' + additive E*';
    document.getElementById('labels').appendChild(label);
  }
  camera = new THREE.PerspectiveCamera(35, width / height, 1, 100000);
  const middle = (list.length - 1) * spacing / 2;
  camera.position.set(middle, tallest * 0.6, tallest * 1.2 + list.length * spacing * 0.9);
  camera.lookAt(middle, tallest * 0.45, 0);
  setTime(0);
  state.ready = true;
}

document.getElementById('play').onclick = () => {
  state.playing = !state.playing;
  document.getElementById('play').textContent = state.playing ? 'Pause' : 'Play';
};
document.getElementById('scrub').oninput = (e) => { state.playing = false; setTime(e.target.value * state.duration); };
document.getElementById('speed').onchange = (e) => { state.speed = Number(e.target.value); };

let last = performance.now();
function tick(now) {
  if (state.ready && state.playing) setTime(state.time + (now - last) / 1000 * state.speed);
  last = now;
  requestAnimationFrame(tick);
}
load().then(() => requestAnimationFrame(tick)).catch((e) => { state.error = String(e); console.error(e); });
