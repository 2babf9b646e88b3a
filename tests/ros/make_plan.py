#!/usr/bin/python3
"""A nav_msgs/GetPlan client for the robot-adapter tests: a rospy ServiceProxy of --service
(default /vit_astar/make_plan). Each --request SX,SY,GX,GY,GYAW[,FRAME] is one call (start
heading 0, frame of both poses FRAME, default map; tolerance --tolerance metres). Prints, per
request, `PLAN <n> <frame>` and one `POSE <x> <y> <yaw>` line per pose, or `ERROR <message>`;
then `DONE`. Prints `READY <md5>` once the service is up (the md5 rospy's GetPlan carries).
"""
import argparse
import math
import sys

import rospy
from geometry_msgs.msg import PoseStamped
from nav_msgs.srv import GetPlan


def say(*words):
    print(' '.join(str(w) for w in words), flush=True)


def pose(frame, x, y, yaw):
    p = PoseStamped()
    p.header.frame_id = frame
    p.pose.position.x, p.pose.position.y = x, y
    p.pose.orientation.z, p.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    return p


def yaw_of(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--service', default='/vit_astar/make_plan')
    ap.add_argument('--request', action='append', default=[])
    ap.add_argument('--tolerance', type=float, default=0.0)
    a = ap.parse_args(rospy.myargv(sys.argv)[1:])
    rospy.init_node('make_plan_client', disable_signals=True)
    rospy.wait_for_service(a.service, timeout=30)
    call = rospy.ServiceProxy(a.service, GetPlan)
    say('READY', GetPlan._md5sum)
    for r in a.request:
        parts = r.split(',')
        sx, sy, gx, gy, gyaw = (float(v) for v in parts[:5])
        frame = parts[5] if len(parts) > 5 else 'map'
        try:
            res = call(start=pose(frame, sx, sy, 0.0), goal=pose('map', gx, gy, gyaw), tolerance=a.tolerance)
        except rospy.ServiceException as e:
            say('ERROR', str(e).replace('\n', ' '))
            continue
        say('PLAN', len(res.plan.poses), res.plan.header.frame_id)
        for p in res.plan.poses:
            say('POSE', f'{p.pose.position.x:.6f}', f'{p.pose.position.y:.6f}', f'{yaw_of(p.pose.orientation):.6f}')
    say('DONE')


if __name__ == '__main__':
    main()
