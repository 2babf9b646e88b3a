#!/usr/bin/python3
"""Publishes a latched nav_msgs/OccupancyGrid on /map, as map_server does, then stays up.

The map is --width x --height cells of --resolution m, origin at --origin X,Y; all cells free
(0) except: a wall (100) along column --wall-col from row 0 up to --wall-rows rows (ROS rows,
bottom first), and unknown (-1) cells in the top-right --unknown x --unknown corner.
--bad-length N publishes N cells of data whatever the size says (a malformed grid).
Prints READY once published.
"""
import argparse
import sys

import rospy
from nav_msgs.msg import OccupancyGrid


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--width', type=int, default=60)
    ap.add_argument('--height', type=int, default=40)
    ap.add_argument('--resolution', type=float, default=0.1)
    ap.add_argument('--origin', default='0,0')
    ap.add_argument('--wall-col', type=int, default=-1)
    ap.add_argument('--wall-rows', type=int, default=0)
    ap.add_argument('--unknown', type=int, default=0)
    ap.add_argument('--bad-length', type=int, default=-1)
    ap.add_argument('--topic', default='/map')
    ap.add_argument('--node', default='map_server')
    a = ap.parse_args(rospy.myargv(sys.argv)[1:])
    rospy.init_node(a.node, disable_signals=True)
    m = OccupancyGrid()
    m.header.frame_id = 'map'
    m.header.stamp = rospy.Time.now()
    m.info.map_load_time = m.header.stamp
    m.info.resolution = a.resolution
    m.info.width, m.info.height = a.width, a.height
    ox, oy = (float(v) for v in a.origin.split(','))
    m.info.origin.position.x, m.info.origin.position.y = ox, oy
    m.info.origin.orientation.w = 1.0
    data = [0] * (a.width * a.height)
    for row in range(min(a.wall_rows, a.height)):
        if 0 <= a.wall_col < a.width:
            data[row * a.width + a.wall_col] = 100
    for row in range(a.height - a.unknown, a.height):
        for col in range(a.width - a.unknown, a.width):
            data[row * a.width + col] = -1
    if a.bad_length >= 0:
        data = (data + [0] * a.bad_length)[:a.bad_length]
    m.data = data
    pub = rospy.Publisher(a.topic, OccupancyGrid, queue_size=1, latch=True)
    pub.publish(m)
    print('READY', flush=True)
    rospy.spin()


if __name__ == '__main__':
    main()
