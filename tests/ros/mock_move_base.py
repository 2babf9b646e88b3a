#!/usr/bin/python3
"""A move_base stand-in for the robot-adapter tests: a real rospy actionlib server named
`move_base` (MoveBaseAction, the topics /move_base/{goal,cancel,status,feedback,result}) that
drives a simulated robot towards its current goal at the robot profile's speed.

Like move_base, a new goal preempts the current one without stopping the robot (the
simulated robot goes on from where it is), a cancel stops it, and only a goal actually reached
is SUCCEEDED. The robot moves in a straight line at `speed.max_vel_x` of --profile (m/s),
then turns to the goal's heading at `speed.max_vel_theta` (rad/s). Its position is published
as the action feedback (base_position); the mock PhaseSpace publisher follows it, so the
adapter sees the robot move. actionlib publishes the status at 5 Hz, as in move_base.

It prints one line per event on stdout (flushed), which the tests read:
  READY
  GOAL <id> <x> <y> <yaw> <frame>
  RESULT <id> SUCCEEDED|ABORTED|PREEMPTED
  CANCEL <id or -> <unix time>        (a message on /move_base/cancel)
While the file --abort-file exists, the goal being driven is ABORTED (as move_base does when
the robot is blocked) and the file is removed.

Options: --start X,Y (initial position), --profile FILE (the robot profile, for its speeds),
--speed M/S (overrides the profile's), --abort-file FILE.
"""
import argparse
import math
import os
import sys
import time

import actionlib
import rospy
import yaml
from actionlib_msgs.msg import GoalID
from move_base_msgs.msg import MoveBaseAction, MoveBaseFeedback, MoveBaseResult

RATE_HZ = 50.0


def say(*words):
    print(' '.join(str(w) for w in words), flush=True)


def yaw_of(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def wrap(a):
    return math.atan2(math.sin(a), math.cos(a))


class MockMoveBase:
    def __init__(self, start, speed, turn_rate, abort_file):
        self.x, self.y = start
        self.yaw = 0.0
        self.speed = speed
        self.turn_rate = turn_rate
        self.abort_file = abort_file
        self.server = actionlib.SimpleActionServer('move_base', MoveBaseAction, self.execute, auto_start=False)
        self.server.start()

    def feedback(self):
        fb = MoveBaseFeedback()
        fb.base_position.header.frame_id = 'map'
        fb.base_position.header.stamp = rospy.Time.now()
        fb.base_position.pose.position.x = self.x
        fb.base_position.pose.position.y = self.y
        fb.base_position.pose.orientation.z = math.sin(self.yaw / 2)
        fb.base_position.pose.orientation.w = math.cos(self.yaw / 2)
        self.server.publish_feedback(fb)

    def execute(self, goal):
        gid = self.server.current_goal.get_goal_id().id
        t = goal.target_pose
        p = t.pose.position
        goal_yaw = yaw_of(t.pose.orientation)
        say('GOAL', gid, f'{p.x:.6f}', f'{p.y:.6f}', f'{goal_yaw:.6f}', t.header.frame_id or '-')
        rate = rospy.Rate(RATE_HZ)
        step = self.speed / RATE_HZ
        turn = self.turn_rate / RATE_HZ
        while True:
            if self.server.is_preempt_requested() or rospy.is_shutdown():
                self.server.set_preempted(MoveBaseResult(), 'mock: preempted')
                say('RESULT', gid, 'PREEMPTED')
                return
            if self.abort_file and os.path.exists(self.abort_file):
                os.remove(self.abort_file)
                self.server.set_aborted(MoveBaseResult(), 'mock: blocked')
                say('RESULT', gid, 'ABORTED')
                return
            dx, dy = p.x - self.x, p.y - self.y
            d = math.hypot(dx, dy)
            if d > 1e-9:
                self.yaw = math.atan2(dy, dx)
                f = min(1.0, step / d)
                self.x, self.y = self.x + dx * f, self.y + dy * f
            else:
                e = wrap(goal_yaw - self.yaw)
                if abs(e) <= 1e-6:
                    self.yaw = goal_yaw
                    self.feedback()
                    self.server.set_succeeded(MoveBaseResult(), 'mock: reached')
                    say('RESULT', gid, 'SUCCEEDED')
                    return
                self.yaw = wrap(self.yaw + max(-turn, min(turn, e)))
            self.feedback()
            rate.sleep()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--start', default='0,0')
    ap.add_argument('--profile', default='')
    ap.add_argument('--speed', type=float, default=0.0)
    ap.add_argument('--abort-file', default='')
    a = ap.parse_args(rospy.myargv(sys.argv)[1:])
    start = tuple(float(v) for v in a.start.split(','))
    speed, turn_rate = 0.5, 1.0
    if a.profile:
        with open(a.profile) as f:
            s = yaml.safe_load(f)['speed']
        speed, turn_rate = float(s['max_vel_x']), float(s['max_vel_theta'])
    if a.speed > 0:
        speed = a.speed
    rospy.init_node('move_base', disable_signals=True)

    def on_cancel(m):
        say('CANCEL', m.id or '-', f'{time.time():.3f}')

    rospy.Subscriber('/move_base/cancel', GoalID, on_cancel)
    MockMoveBase(start, speed, turn_rate, a.abort_file)
    say('READY', f'speed={speed}', f'turn={turn_rate}')
    rospy.spin()


if __name__ == '__main__':
    main()
