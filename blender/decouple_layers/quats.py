"""Quaternion arrays: [..., 4] as (w, x, y, z), Hamilton product, as Decouple's core/quaternion.h.

Blender's mathutils works one quaternion at a time; a long action has frames x bones of them, so
the add-on does its arithmetic on numpy arrays.
"""

import numpy as np


def multiply(a, b):
    """a * b for quaternion arrays that broadcast against each other ([..., 4], w first)."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack((aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw), axis=-1)


def conjugate(q):
    """The inverse of unit quaternions q [..., 4]."""
    return q * np.array((1.0, -1.0, -1.0, -1.0))


def normalized(q):
    """q [..., 4] scaled to unit length; raises ValueError on a zero or non-finite quaternion."""
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    if not np.all(np.isfinite(n)) or np.any(n < 1e-12):
        raise ValueError("a rotation key is zero or not a number")
    return q / n


def positive(q):
    """q with w >= 0: the same rotations, each the short way round from the identity (what a power
    or Blender's Combine blend of the quaternion turns through)."""
    return np.where(q[..., :1] < 0.0, -q, q)


def continuous(q):
    """q [frames, ..., 4] with each frame's sign flipped to the hemisphere of the frame before, so
    keys interpolate the short way between frames. Same rotations."""
    out = np.array(q, dtype=float)
    for f in range(1, len(out)):
        flip = np.sum(out[f] * out[f - 1], axis=-1) < 0.0
        out[f][flip] *= -1.0
    return out


def power(q, t):
    """q^t for unit quaternions q [..., 4] and exponents t broadcasting against q[..., 0]: the
    rotation about q's axis by t times its angle (q taken with w >= 0)."""
    q = positive(q)
    t = np.asarray(t, dtype=float)
    vec = q[..., 1:]
    s = np.linalg.norm(vec, axis=-1)
    half = np.arctan2(s, q[..., 0])
    scaled = half * t
    axis = np.divide(vec, s[..., None], out=np.zeros_like(vec), where=s[..., None] > 1e-15)
    return np.concatenate((np.cos(scaled)[..., None], axis * np.sin(scaled)[..., None]), axis=-1)


def rotate(q, v):
    """Vectors v [..., 3] rotated by unit quaternions q [..., 4]."""
    p = np.concatenate((np.zeros(v.shape[:-1] + (1,)), v), axis=-1)
    return multiply(multiply(q, p), conjugate(q))[..., 1:]
