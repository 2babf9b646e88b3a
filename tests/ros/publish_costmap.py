#!/usr/bin/python3
"""Publishes a latched nav_msgs/OccupancyGrid as costmap_2d publishes move_base's global costmap.

Values are costmap_2d's published ones: 0 free, 1..98 costs, 99 inscribed, 100 lethal, -1
unknown. The map is --width x --height cells of --resolution m at the origin; all free except a
lethal wall (100) along column --wall-col from ROS row 0 (the bottom) up to --wall-rows rows,
and a band of cost --band-value over columns --band-cols A,B (inclusive) and rows --band-rows
A,B (inclusive, ROS rows). Prints READY once published, then stays up.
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
    ap.add_argument('--wall-col', type=int, default=-1)
    ap.add_argument('--wall-rows', type=int, default=0)
    ap.add_argument('--band-cols', default='0,-1')
    ap.add_argument('--band-rows', default='0,-1')
    ap.add_argument('--band-value', type=int, default=98)
    ap.add_argument('--topic', default='/move_base/global_costmap/costmap')
    a = ap.parse_args(rospy.myargv(sys.argv)[1:])
    rospy.init_node('global_costmap', disable_signals=True)
    m = OccupancyGrid()
    m.header.frame_id = 'map'
    m.header.stamp = rospy.Time.now()
    m.info.map_load_time = m.header.stamp
    m.info.resolution = a.resolution
    m.info.width, m.info.height = a.width, a.height
    m.info.origin.orientation.w = 1.0
    data = [0] * (a.width * a.height)
    c0, c1 = (int(v) for v in a.band_cols.split(','))
    r0, r1 = (int(v) for v in a.band_rows.split(','))
    for row in range(max(r0, 0), min(r1 + 1, a.height)):
        for col in range(max(c0, 0), min(c1 + 1, a.width)):
            data[row * a.width + col] = a.band_value
    for row in range(min(a.wall_rows, a.height)):
        if 0 <= a.wall_col < a.width:
            data[row * a.width + a.wall_col] = 100
    m.data = data
    pub = rospy.Publisher(a.topic, OccupancyGrid, queue_size=1, latch=True)
    pub.publish(m)
    print('READY', flush=True)
    rospy.spin()


if __name__ == '__main__':
    main()
