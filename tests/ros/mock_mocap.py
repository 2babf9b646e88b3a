#!/usr/bin/python3
"""A motion-capture driver stand-in for the robot-adapter's localisation tests: publishes the
pose of a robot's tracker, as one of the real drivers does, for a simulated robot base that
stands at --pose X,Y,YAW (map frame, metres and radians) with the tracker mounted at --mount
X,Y,Z,ROLL,PITCH,YAW (the base's pose in the tracker's frame, metres and radians).

--driver:
  phasespace-sdk   phasespace/Rigids on /phasespace_rigids, millimetres, y-up tracking frame
                   (PhaseSpace's example node), no stamp;
  phasespace-msgs  phasespace_msgs/Rigids on /phasespace/rigids (header stamped), metres, z up;
  pose-stamped     geometry_msgs/PoseStamped on /vrpn_client_node/<--body>/pose (vrpn style);
  tf               tf2_msgs/TFMessage on /tf, odom -> robot (as PhaseSpace's node broadcasts).
Stamps are "now" minus --stamp-age seconds. The PhaseSpace messages carry another rigid body
(id 99) so that the adapter has to pick its own by id; the tf message carries another frame.
The PhaseSpace message classes come from the vendors' field lists (phasespace_defs.py).
Prints `READY <type> <md5>` once registered.
"""
import argparse
import math
import os
import sys

import rospy
from geometry_msgs.msg import PoseStamped, TransformStamped
from tf2_msgs.msg import TFMessage

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import phasespace_defs  # noqa: E402
from quat import axis_angle, qconj, qmul, qrot  # noqa: E402


def rpy(roll, pitch, yaw):
    return qmul(qmul(axis_angle((0, 0, 1), yaw), axis_angle((0, 1, 0), pitch)), axis_angle((1, 0, 0), roll))


def tracker_pose(base, mount):
    """The tracker's pose in the map (REP 103): T_map_tracker = T_map_base * T_tracker_base^-1."""
    bx, by, byaw = base
    q_base = axis_angle((0, 0, 1), byaw)
    q_tr = qmul(q_base, qconj(rpy(*mount[3:])))
    d = qrot(q_tr, mount[:3])
    return (bx - d[0], by - d[1], 0.0 - d[2]), q_tr


def to_y_up_mm(p, q):
    """Map (REP 103) to PhaseSpace's y-up frame in millimetres: the inverse of
    (x, y, z)_map = (x, -z, y)_tracking, i.e. C^-1 with C = +90 degrees about x."""
    c = axis_angle((1, 0, 0), math.pi / 2)
    pt = qrot(qconj(c), p)
    qt = qmul(qmul(qconj(c), q), c)
    return tuple(v * 1000.0 for v in pt), qt


def floats(text, n):
    v = [float(x) for x in text.split(',')]
    if len(v) != n:
        raise SystemExit(f'expected {n} comma-separated numbers, got {text!r}')
    return v


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--driver', required=True,
                    choices=['phasespace-sdk', 'phasespace-msgs', 'pose-stamped', 'tf'])
    ap.add_argument('--id', type=int, default=1)
    ap.add_argument('--body', default='robot')
    ap.add_argument('--pose', default='0,0,0')
    ap.add_argument('--mount', default='0,0,0,0,0,0')
    ap.add_argument('--rate', type=float, default=50.0)
    ap.add_argument('--stamp-age', type=float, default=0.0)
    a = ap.parse_args(rospy.myargv(sys.argv)[1:])
    base = floats(a.pose, 3)
    mount = floats(a.mount, 6)
    p, q = tracker_pose(base, mount)
    rospy.init_node('mock_mocap', disable_signals=True)

    if a.driver in ('phasespace-sdk', 'phasespace-msgs'):
        type_name = 'phasespace/Rigids' if a.driver == 'phasespace-sdk' else 'phasespace_msgs/Rigids'
        topic = '/phasespace_rigids' if a.driver == 'phasespace-sdk' else '/phasespace/rigids'
        Rigids, Rigid = phasespace_defs.classes(type_name)
        if a.driver == 'phasespace-sdk':
            p, q = to_y_up_mm(p, q)
        pub = rospy.Publisher(topic, Rigids, queue_size=10)
        md5 = Rigids._md5sum

        def message(stamp, n):
            r = Rigid(id=a.id, flags=0, time=n, cond=1.0)
            r.x, r.y, r.z = p
            r.qw, r.qx, r.qy, r.qz = q
            other = Rigid(id=99, x=500.0, y=500.0, z=500.0, qw=1.0, cond=1.0)
            m = Rigids(rigids=[other, r])
            if a.driver == 'phasespace-msgs':
                m.header.stamp = stamp
                m.header.frame_id = 'phasespace'
            return m
    elif a.driver == 'pose-stamped':
        type_name = 'geometry_msgs/PoseStamped'
        pub = rospy.Publisher(f'/vrpn_client_node/{a.body}/pose', PoseStamped, queue_size=10)
        md5 = PoseStamped._md5sum

        def message(stamp, n):
            m = PoseStamped()
            m.header.stamp, m.header.frame_id = stamp, 'world'
            m.pose.position.x, m.pose.position.y, m.pose.position.z = p
            o = m.pose.orientation
            o.w, o.x, o.y, o.z = q
            return m
    else:
        type_name = 'tf2_msgs/TFMessage'
        pub = rospy.Publisher('/tf', TFMessage, queue_size=10)
        md5 = TFMessage._md5sum

        def message(stamp, n):
            def tf(child, pos, rot):
                t = TransformStamped()
                t.header.stamp, t.header.frame_id, t.child_frame_id = stamp, 'odom', child
                v = t.transform.translation
                v.x, v.y, v.z = pos
                r = t.transform.rotation
                r.w, r.x, r.y, r.z = rot
                return t
            return TFMessage(transforms=[tf('other', (5.0, 5.0, 0.0), (1.0, 0.0, 0.0, 0.0)), tf('robot', p, q)])

    print('READY', type_name, md5, flush=True)
    rate = rospy.Rate(a.rate)
    n = 0
    while not rospy.is_shutdown():
        n += 1
        pub.publish(message(rospy.Time.now() - rospy.Duration.from_sec(a.stamp_age), n))
        rate.sleep()


if __name__ == '__main__':
    main()
