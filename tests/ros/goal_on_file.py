#!/usr/bin/python3
"""A goal publisher for the robot-adapter tests that sends at a moment the test picks: a rospy
publisher of geometry_msgs/PoseStamped on --topic (default /vit_astar/goal, map frame). Each
time the file --trigger appears it reads `X Y` from it, removes it and publishes that goal
(once at least one subscriber is connected), printing `SENT <x> <y> <unix time>`.
Prints `READY` once registered with the master.
"""
import argparse
import os
import sys
import time

import rospy
from geometry_msgs.msg import PoseStamped


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--topic', default='/vit_astar/goal')
    ap.add_argument('--trigger', required=True)
    a = ap.parse_args(rospy.myargv(sys.argv)[1:])
    rospy.init_node('goal_on_file', disable_signals=True)
    pub = rospy.Publisher(a.topic, PoseStamped, queue_size=10)
    print('READY', flush=True)
    while not rospy.is_shutdown():
        if not os.path.exists(a.trigger):
            time.sleep(0.01)
            continue
        with open(a.trigger) as f:
            words = f.read().split()
        os.remove(a.trigger)
        x, y = float(words[0]), float(words[1])
        deadline = time.time() + 10.0
        while pub.get_num_connections() == 0 and time.time() < deadline:
            time.sleep(0.01)
        m = PoseStamped()
        m.header.frame_id = 'map'
        m.header.stamp = rospy.Time.now()
        m.pose.position.x, m.pose.position.y = x, y
        m.pose.orientation.w = 1.0
        pub.publish(m)
        print('SENT', x, y, f'{time.time():.3f}', flush=True)


if __name__ == '__main__':
    main()
