"""Quaternion helpers of the ROS test peers: (w, x, y, z) tuples, Hamilton products."""

import math


def qmul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def qconj(q):
    return (q[0], -q[1], -q[2], -q[3])


def qrot(q, v):
    """The vector `v` rotated by the unit quaternion `q`."""
    r = qmul(qmul(q, (0.0, v[0], v[1], v[2])), qconj(q))
    return r[1:]


def axis_angle(axis, angle):
    s, c = math.sin(angle / 2), math.cos(angle / 2)
    return (c, axis[0] * s, axis[1] * s, axis[2] * s)


def yaw_of(q):
    w, x, y, z = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
