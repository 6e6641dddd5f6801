"""An armature's action as a Decouple clip, and a clip's motion back as keys on the rig's own bones.

The clip follows Decouple's conventions (infer/FORMAT.md, design.md): joints parents first, the zero
pose is the armature's rest pose, offsets, end sites and root positions in the armature's own
space made Y-up (Blender's Z-up turned -90 degrees about X, which undoes the BVH importer's axis
conversion), in Blender units times the object's scale. A bone's pose rotation B_j (its F-curves, in the bone's rest frame)
becomes the clip's local rotation

    R_j = P_j B_j P_j^-1,    P_j = W Q_j,

with Q_j the bone's rest orientation in armature space and W the turn that stands the armature's
space upright (the object's place and facing in the scene do not count): the clip's
joint frames are all aligned with the world at rest, as a BVH file's are. Writing back inverts this
exactly, so the rig's rest pose is never touched.

Nothing here changes the scene: readers read F-curves (never `frame_set`, which would run
constraints and drivers), and `write_*` build new actions the caller hangs into the NLA.
"""

import math

import numpy as np
from mathutils import Euler, Matrix, Quaternion, Vector

from . import quats

Z_UP_TO_Y_UP = Matrix.Rotation(-math.pi / 2.0, 4, "X")  # Blender (x, y, z) -> Decouple (x, z, -y)
MAX_FRAMES = 200_000  # about half an hour at 120 fps; a longer range is a mistake, not a take


class RigError(Exception):
    """A one-line reason the armature or action cannot be decoupled (shown in Blender's report area)."""


def _tree(bone):
    """`bone` and everything under it, parents first."""
    out, stack = [], [bone]
    while stack:
        b = stack.pop()
        out.append(b)
        stack.extend(reversed(b.children))
    return out


class RigSpace:
    """The armature's bones as a clip skeleton: the largest bone tree (a rig's other roots, such as
    IK targets, are left alone), parents first, with each bone's P_j and rest head and tail."""

    def __init__(self, ob):
        if ob is None or ob.type != "ARMATURE":
            raise RigError("select an armature")
        roots = [b for b in ob.data.bones if b.parent is None]
        if not roots:
            raise RigError(f"armature '{ob.name}' has no bones")
        self.object = ob
        self.bones = max((_tree(r) for r in roots), key=len)
        self.names = [b.name for b in self.bones]
        index = {b.name: i for i, b in enumerate(self.bones)}
        self.parents = [index[b.parent.name] if b.parent else -1 for b in self.bones]
        for b in self.bones[1:]:
            if not b.use_inherit_rotation:
                raise RigError(f"bone '{b.name}' does not inherit its parent's rotation; Decouple needs a plain chain")
        _, rotation, scale = ob.matrix_world.decompose()
        if max(scale) - min(scale) > 1e-4 * max(scale) or min(scale) <= 0.0:
            raise RigError(f"object '{ob.name}' is scaled unevenly ({scale.x:g}, {scale.y:g}, {scale.z:g}); apply its scale first")
        # W: the armature's space stood upright, in the object's units. Where the object stands
        # and which way it faces in the scene is not the motion's: only its tilt (an FBX import's
        # 90 degrees about X, which makes the armature's Y the world's up) is undone.
        up = rotation.inverted() @ Vector((0.0, 0.0, 1.0))
        turn = Z_UP_TO_Y_UP.to_quaternion() @ up.rotation_difference(Vector((0.0, 0.0, 1.0)))
        world = turn.to_matrix().to_4x4() @ Matrix.Scale(scale.x, 4)
        self.world = np.array(world)  # 4 x 4, armature space -> Decouple's world
        self.turn = np.array(turn)  # W as (w, x, y, z)
        rest = [Quaternion(b.matrix_local.to_quaternion()) for b in self.bones]
        self.p = quats.multiply(self.turn, np.array([tuple(q) for q in rest]))  # [J, 4] P_j = W Q_j
        self.rest_axes = np.array([np.array(b.matrix_local.to_3x3()) for b in self.bones])  # [J, 3, 3]
        self.heads = np.array([tuple(b.head_local) for b in self.bones])  # armature space
        self.tails = np.array([tuple(b.tail_local) for b in self.bones])

    def _to_world(self, points):
        return points @ self.world[:3, :3].T + self.world[:3, 3]

    def offsets(self):
        """[J, 3] each joint's rest offset from its parent (the root's: its rest position), world units."""
        heads = self._to_world(self.heads)
        parents = np.array(self.parents)
        out = heads.copy()
        out[1:] = heads[1:] - heads[parents[1:]]
        return out

    def end_sites(self):
        """[J, 3] the bone's tail as the End Site of joints that end a chain, NaN for the others.

        Blender's BVH importer cannot make a bone of zero length: a BVH End Site of (0, 0, 0)
        (Bandai's hands, head and toes) becomes a 0.1-unit stub along the armature's +Z. Such a
        stub reads as the zero End Site it stands for; the mapping would take it for a direction."""
        ends = np.full((len(self.bones), 3), np.nan)
        for j, b in enumerate(self.bones):
            if not b.children:
                tail = self.tails[j] - self.heads[j]
                stub = abs(tail[0]) < 1e-9 and abs(tail[1]) < 1e-9 and abs(tail[2] - 0.1) < 1e-5
                ends[j] = 0.0 if stub else tail @ self.world[:3, :3].T
        return ends

    def clip_rotations(self, basis):
        """basis [F, J, 4] pose-bone rotations -> [F, J, 4] the clip's local rotations R_j."""
        return quats.multiply(quats.multiply(self.p, basis), quats.conjugate(self.p))

    def basis_rotations(self, rotations):
        """The inverse of clip_rotations, continuous from frame to frame."""
        return quats.continuous(quats.multiply(quats.multiply(quats.conjugate(self.p), rotations), self.p))

    def root_positions(self, location):
        """location [F, 3] the root bone's pose location -> [F, 3] its head in the world."""
        root = self.bones[0]
        moved = location @ self.rest_axes[0].T if root.use_local_location else location
        return self._to_world(self.heads[0] + moved)

    def joint_positions(self, locations):
        """locations [F, J, 3] every bone's pose location -> [F, J, 3] each joint's local position
        in the clip (its offset moved by the location, in the rest frame of the bone as Blender
        applies it; a connected bone cannot move). Row 0 is the root's world position."""
        out = np.repeat(self.offsets()[None], len(locations), axis=0)
        out[:, 0] = self.root_positions(locations[:, 0])
        for j, b in enumerate(self.bones[1:], start=1):
            if b.use_connect:
                continue
            moved = locations[:, j] @ self.rest_axes[j].T if b.use_local_location else locations[:, j]
            out[:, j] += moved @ self.world[:3, :3].T
        return out

    def root_location(self, positions):
        """The inverse of root_positions: world positions [F, 3] -> the root's pose location."""
        inverse = np.linalg.inv(self.world)
        moved = positions @ inverse[:3, :3].T + inverse[:3, 3] - self.heads[0]
        return moved @ self.rest_axes[0] if self.bones[0].use_local_location else moved


def action_frames(action):
    """The whole frames an action covers, as an int array (its keys' range, first to last)."""
    start, end = action.frame_range
    first, last = int(math.floor(start + 1e-6)), int(math.ceil(end - 1e-6))
    if last - first + 1 > MAX_FRAMES:
        raise RigError(f"action '{action.name}' spans {last - first + 1} frames; at most {MAX_FRAMES}")
    if last <= first:
        raise RigError(f"action '{action.name}' has a single frame; a split needs motion")
    return np.arange(first, last + 1)


def _channel(action, path, index, frames, default):
    fc = action.fcurves.find(path, index=index)
    if fc is None:
        return np.full(len(frames), float(default))
    values = np.array([fc.evaluate(f) for f in frames])
    if not np.all(np.isfinite(values)):
        raise RigError(f"action '{action.name}': {path}[{index}] has a key that is not a number")
    return values


def bone_path(name, prop):
    """The F-curve data path of a pose bone's property."""
    return 'pose.bones["%s"].%s' % (name.replace("\\", "\\\\").replace('"', '\\"'), prop)


def read_basis(space, action, frames, modes=None, progress=None):
    """The action's pose-bone rotations [F, J, 4] (w, x, y, z) and the root's location [F, 3] at
    `frames`, from its F-curves in each bone's rotation mode (`modes` {bone: mode} where the
    action was keyed in other modes than the bones have now; channels without a curve hold the
    pose's current value). progress(fraction) is called as bones are read."""
    pose = space.object.pose.bones
    out = np.empty((len(frames), len(space.bones), 4))
    for j, name in enumerate(space.names):
        pb = pose[name]
        mode = (modes or {}).get(name, pb.rotation_mode)
        if mode == "QUATERNION":
            q = np.stack([_channel(action, bone_path(name, "rotation_quaternion"), i, frames, pb.rotation_quaternion[i])
                          for i in range(4)], axis=-1)
        elif mode == "AXIS_ANGLE":
            aa = [_channel(action, bone_path(name, "rotation_axis_angle"), i, frames, pb.rotation_axis_angle[i]) for i in range(4)]
            q = np.array([tuple(Quaternion((x, y, z), a)) for a, x, y, z in zip(*aa)])
        else:
            e = [_channel(action, bone_path(name, "rotation_euler"), i, frames, pb.rotation_euler[i]) for i in range(3)]
            q = np.array([tuple(Euler(v, mode).to_quaternion()) for v in zip(*e)])
        try:
            out[:, j] = quats.normalized(q)
        except ValueError:
            raise RigError(f"action '{action.name}': bone '{name}' has a zero rotation key") from None
        if progress:
            progress((j + 1) / len(space.bones))
    root = pose[space.names[0]]
    location = np.stack([_channel(action, bone_path(space.names[0], "location"), i, frames, root.location[i]) for i in range(3)],
                        axis=-1)
    return out, location


def read_locations(space, action, frames):
    """[F, J, 3] every bone's pose location from the action's F-curves (the pose's current value
    where a channel has no curve), or None when only the root's is keyed (most rigs)."""
    pose = space.object.pose.bones
    if not any(action.fcurves.find(bone_path(n, "location"), index=i) for n in space.names[1:] for i in range(3)):
        return None
    return np.stack([np.stack([_channel(action, bone_path(n, "location"), i, frames, pose[n].location[i]) for i in range(3)], axis=-1)
                     for n in space.names], axis=1)


def hips_chain(space):
    """The bones from the root down to the hips, where the body first branches (the legs and the
    spine): just the root on most mocap rigs, a root bone and the pelvis on game rigs."""
    chain = [space.bones[0]]
    while len(chain[-1].children) == 1:
        chain.append(chain[-1].children[0])
    return chain


def check_moves_body(space, action):
    """Raises RigError unless `action` keys the hips (or a bone above them): a take of a body."""
    chain = hips_chain(space)
    paths = {bone_path(b.name, p) for b in chain for p in ("location", "rotation_quaternion", "rotation_euler", "rotation_axis_angle")}
    if not any(fc.data_path in paths for fc in action.fcurves):
        raise RigError(f"action '{action.name}' has no keys on '{chain[-1].name}' (the hips of '{space.object.name}'): "
                       "a split needs a take of the whole body")


def set_keys(action, path, index, frames, values, group):
    """One F-curve of `action` keyed at every frame, linear between them (replacing any before)."""
    old = action.fcurves.find(path, index=index)
    if old is not None:
        action.fcurves.remove(old)
    fc = action.fcurves.new(path, index=index, action_group=group)
    fc.keyframe_points.add(len(frames))
    co = np.empty(2 * len(frames), dtype=np.float32)
    co[0::2], co[1::2] = frames, values
    fc.keyframe_points.foreach_set("co", co)
    fc.keyframe_points.foreach_set("interpolation", np.ones(len(frames), dtype=np.int32))  # LINEAR
    fc.update()
    return fc


def write_pose(space, action, frames, basis, location):
    """Keys rotation_quaternion of every bone of `space` and the root's location on `action`."""
    for j, name in enumerate(space.names):
        for i in range(4):
            set_keys(action, bone_path(name, "rotation_quaternion"), i, frames, basis[:, j, i], name)
    for i in range(3):
        set_keys(action, bone_path(space.names[0], "location"), i, frames, location[:, i], space.names[0])


def replaced_paths(space):
    """The data paths a split rewrites: every bone's rotation (all modes) and the root's location."""
    paths = {bone_path(space.names[0], "location")}
    for name in space.names:
        paths |= {bone_path(name, p) for p in ("rotation_quaternion", "rotation_euler", "rotation_axis_angle")}
    return paths
