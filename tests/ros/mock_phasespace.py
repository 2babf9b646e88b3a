#!/usr/bin/python3
"""A PhaseSpace motion-capture stand-in for the robot-adapter tests: publishes
phasespace/Rigids as PhaseSpace's example node does (Rigid[] with id, flags, time, x, y, z,
qw, qx, qy, qz, cond; raw OWL millimetres in the y-up tracking frame) on /phasespace_rigids at
--rate Hz, for one rigid body.

The body sits at --start X,Y and follows the simulated robot of the mock move_base (its action
feedback), so the pose the adapter sees is where the mock drove. While the file named by
--dropout-file exists, the body is reported with cond = -1 (a dropout: no pose). Another rigid
body (id 99, always visible) is included so that the adapter has to pick its own by id.

The message classes are generated at start from the vendor's field list (phasespace_defs.py,
genpy: rospy's own generator), not from the adapter's files.
"""
import argparse
import math
import os
import sys

import rospy
from move_base_msgs.msg import MoveBaseActionFeedback

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import phasespace_defs  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--id', type=int, default=1)
    ap.add_argument('--start', default='0,0')
    ap.add_argument('--rate', type=float, default=100.0)
    ap.add_argument('--topic', default='/phasespace_rigids')
    ap.add_argument('--dropout-file', default='')
    a = ap.parse_args(rospy.myargv(sys.argv)[1:])
    Rigids, Rigid = phasespace_defs.classes('phasespace/Rigids')
    state = {'x': 0.0, 'y': 0.0, 'yaw': 0.0}
    state['x'], state['y'] = (float(v) for v in a.start.split(','))

    def on_feedback(m):
        p = m.feedback.base_position.pose
        state['x'], state['y'] = p.position.x, p.position.y
        q = p.orientation
        state['yaw'] = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))

    rospy.init_node('mock_phasespace', disable_signals=True)
    rospy.Subscriber('/move_base/feedback', MoveBaseActionFeedback, on_feedback)
    pub = rospy.Publisher(a.topic, Rigids, queue_size=10)
    print('READY', Rigids._md5sum, flush=True)
    rate = rospy.Rate(a.rate)
    n = 0
    while not rospy.is_shutdown():
        n += 1
        dropped = bool(a.dropout_file) and os.path.exists(a.dropout_file)
        r = Rigid()
        r.id, r.flags, r.time = a.id, 0, n
        # Map (x, y, z) in metres -> y-up millimetres: (x, y, z)_map = (x, -z, y)_tracking, and a
        # heading about map z is a rotation about tracking y.
        r.x, r.y, r.z = state['x'] * 1000.0, 0.45 * 1000.0, -state['y'] * 1000.0
        r.qw, r.qx, r.qy, r.qz = math.cos(state['yaw'] / 2), 0.0, math.sin(state['yaw'] / 2), 0.0
        r.cond = -1.0 if dropped else 1.0
        other = Rigid()
        other.id, other.x, other.z, other.qw, other.cond = 99, 50000.0, -50000.0, 1.0, 1.0
        pub.publish(Rigids(rigids=[other, r]))
        rate.sleep()


if __name__ == '__main__':
    main()
