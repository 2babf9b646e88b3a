#!/usr/bin/python3
"""The navigation stack's side of the robot-adapter's localisation and goal tests, as plain
rospy: the robot's odometry and a tf reader, and a watcher of move_base's own goal topic.

- Broadcasts the robot's `odom -> base` on /tf (tf2_msgs/TFMessage) at --rate Hz:
  --odom-base X,Y,Z,YAW (metres, radians), frames --odom and --base.
- Reads /tf for the adapter's `map -> odom` and composes it with that `odom -> base`, as a tf
  listener does for `map -> base`; prints `MAP_BASE <x> <y> <yaw> <n>` (n: map -> odom
  transforms received so far) at most 5 times a second.
- Subscribes to --watch (default /move_base_simple/goal, geometry_msgs/PoseStamped), which
  move_base consumes: prints `WATCHED <x> <y>` for each message and `WATCH_COUNT <n>` twice a
  second, so a test can tell that the subscriber is alive and how much it received.
Prints `READY` once registered.
"""
import argparse
import math
import os
import sys
import threading

import rospy
from geometry_msgs.msg import PoseStamped, TransformStamped
from tf2_msgs.msg import TFMessage

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from quat import qmul, qrot, yaw_of  # noqa: E402


def say(*words):
    print(' '.join(str(w) for w in words), flush=True)


def compose(a, b):
    """a * b for transforms given as (position, (w, x, y, z))."""
    (pa, qa), (pb, qb) = a, b
    d = qrot(qa, pb)
    return (pa[0] + d[0], pa[1] + d[1], pa[2] + d[2]), qmul(qa, qb)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--odom', default='odom')
    ap.add_argument('--base', default='base')
    ap.add_argument('--map', default='map')
    ap.add_argument('--odom-base', default='0,0,0,0')
    ap.add_argument('--rate', type=float, default=50.0)
    ap.add_argument('--watch', default='/move_base_simple/goal')
    a = ap.parse_args(rospy.myargv(sys.argv)[1:])
    x, y, z, yaw = (float(v) for v in a.odom_base.split(','))
    odom_base = ((x, y, z), (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)))
    lock = threading.Lock()
    state = {'map_odom': None, 'n': 0, 'watched': 0}

    def on_tf(m):
        for t in m.transforms:
            if t.header.frame_id.lstrip('/') == a.map and t.child_frame_id.lstrip('/') == a.odom:
                v, r = t.transform.translation, t.transform.rotation
                with lock:
                    state['map_odom'] = ((v.x, v.y, v.z), (r.w, r.x, r.y, r.z))
                    state['n'] += 1

    def on_watched(m):
        with lock:
            state['watched'] += 1
        say('WATCHED', m.pose.position.x, m.pose.position.y)

    rospy.init_node('nav_peer', disable_signals=True)
    pub = rospy.Publisher('/tf', TFMessage, queue_size=100)
    rospy.Subscriber('/tf', TFMessage, on_tf, queue_size=100)
    rospy.Subscriber(a.watch, PoseStamped, on_watched, queue_size=10)
    say('READY')
    rate = rospy.Rate(a.rate)
    i = 0
    while not rospy.is_shutdown():
        i += 1
        t = TransformStamped()
        t.header.stamp, t.header.frame_id, t.child_frame_id = rospy.Time.now(), a.odom, a.base
        (t.transform.translation.x, t.transform.translation.y,
         t.transform.translation.z) = odom_base[0]
        r = t.transform.rotation
        r.w, r.x, r.y, r.z = odom_base[1]
        pub.publish(TFMessage(transforms=[t]))
        with lock:
            mo, n, watched = state['map_odom'], state['n'], state['watched']
        if mo is not None and i % max(1, int(a.rate / 5)) == 0:
            p, q = compose(mo, odom_base)
            say('MAP_BASE', f'{p[0]:.6f}', f'{p[1]:.6f}', f'{yaw_of(q):.6f}', n)
        if i % max(1, int(a.rate / 2)) == 0:
            say('WATCH_COUNT', watched)
        rate.sleep()


if __name__ == '__main__':
    main()
