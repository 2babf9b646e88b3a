#!/usr/bin/python3
"""A PhaseSpace motion-capture stand-in for the robot-adapter tests: publishes
phasespace_msgs/Rigids (the common driver message: Rigid[] with id, flags, time, x, y, z,
qw, qx, qy, qz, cond) on /phasespace/rigids at --rate Hz, for one rigid body.

The body sits at --start X,Y and follows the simulated robot of the mock move_base (its action
feedback), so the pose the adapter sees is where the mock drove. While the file named by
--dropout-file exists, the body is reported with cond = -1 (a dropout: no pose). Another rigid
body (id 99, always visible) is included so that the adapter has to pick its own by id.

The message classes are generated at start from the same field definitions the adapter vendors
(genpy, rospy's own generator), so no phasespace_msgs package needs to be installed.
"""
import argparse
import math
import os
import sys

import genpy.dynamic
import rospy
from move_base_msgs.msg import MoveBaseActionFeedback

HERE = os.path.dirname(os.path.abspath(__file__))
MSG_DIR = os.path.join(HERE, '..', '..', 'services', 'robot-adapter', 'ros_msgs', 'phasespace_msgs', 'msg')


def rigids_classes():
    rigid = open(os.path.join(MSG_DIR, 'Rigid.msg')).read()
    rigids = open(os.path.join(MSG_DIR, 'Rigids.msg')).read()
    text = rigids + '\n' + '=' * 80 + '\nMSG: phasespace_msgs/Rigid\n' + rigid
    classes = genpy.dynamic.generate_dynamic('phasespace_msgs/Rigids', text)
    return classes['phasespace_msgs/Rigids'], classes['phasespace_msgs/Rigid']


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--id', type=int, default=1)
    ap.add_argument('--start', default='0,0')
    ap.add_argument('--rate', type=float, default=100.0)
    ap.add_argument('--topic', default='/phasespace/rigids')
    ap.add_argument('--dropout-file', default='')
    a = ap.parse_args(rospy.myargv(sys.argv)[1:])
    Rigids, Rigid = rigids_classes()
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
        r.x, r.y, r.z = state['x'], state['y'], 0.45
        r.qw, r.qx, r.qy, r.qz = math.cos(state['yaw'] / 2), 0.0, 0.0, math.sin(state['yaw'] / 2)
        r.cond = -1.0 if dropped else 1.0
        other = Rigid()
        other.id, other.x, other.y, other.qw, other.cond = 99, 50.0, 50.0, 1.0, 1.0
        pub.publish(Rigids(rigids=[other, r]))
        rate.sleep()


if __name__ == '__main__':
    main()
