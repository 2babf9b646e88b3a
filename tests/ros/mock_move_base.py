#!/usr/bin/python3
"""A move_base stand-in for the robot-adapter tests: a real rospy actionlib server named
`move_base` (MoveBaseAction, the topics /move_base/{goal,cancel,status,feedback,result}) that
"drives" a simulated robot to each goal in a straight line and reports SUCCEEDED.

It prints one line per event on stdout (flushed), which the tests read:
  READY
  GOAL <id> <x> <y> <yaw> <frame>
  RESULT <id> SUCCEEDED|ABORTED|PREEMPTED
The simulated position is published as the action feedback (base_position); the mock
PhaseSpace publisher follows it, so the adapter sees the robot move.

Options: --start X,Y (initial position), --goal-time S (seconds per goal), --abort-first N
(abort the first N goals, as move_base does when the robot is blocked).
"""
import argparse
import math
import sys

import actionlib
import rospy
from move_base_msgs.msg import MoveBaseAction, MoveBaseFeedback, MoveBaseResult


def say(*words):
    print(' '.join(str(w) for w in words), flush=True)


def yaw_of(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


class MockMoveBase:
    def __init__(self, start, goal_time, abort_first):
        self.x, self.y = start
        self.yaw = 0.0
        self.goal_time = goal_time
        self.abort_left = abort_first
        self.server = actionlib.SimpleActionServer('move_base', MoveBaseAction, self.execute, auto_start=False)
        self.server.start()

    def execute(self, goal):
        gid = self.server.current_goal.get_goal_id().id
        t = goal.target_pose
        p = t.pose.position
        say('GOAL', gid, f'{p.x:.6f}', f'{p.y:.6f}', f'{yaw_of(t.pose.orientation):.6f}', t.header.frame_id or '-')
        if self.abort_left > 0:
            self.abort_left -= 1
            rospy.sleep(0.1)
            self.server.set_aborted(MoveBaseResult(), 'mock: blocked')
            say('RESULT', gid, 'ABORTED')
            return
        steps = max(1, int(self.goal_time / 0.02))
        x0, y0 = self.x, self.y
        self.yaw = math.atan2(p.y - y0, p.x - x0) if (p.x, p.y) != (x0, y0) else self.yaw
        rate = rospy.Rate(50)
        for i in range(1, steps + 1):
            if self.server.is_preempt_requested() or rospy.is_shutdown():
                self.server.set_preempted(MoveBaseResult(), 'mock: preempted')
                say('RESULT', gid, 'PREEMPTED')
                return
            f = i / steps
            self.x, self.y = x0 + (p.x - x0) * f, y0 + (p.y - y0) * f
            fb = MoveBaseFeedback()
            fb.base_position.header.frame_id = 'map'
            fb.base_position.header.stamp = rospy.Time.now()
            fb.base_position.pose.position.x = self.x
            fb.base_position.pose.position.y = self.y
            fb.base_position.pose.orientation.z = math.sin(self.yaw / 2)
            fb.base_position.pose.orientation.w = math.cos(self.yaw / 2)
            self.server.publish_feedback(fb)
            rate.sleep()
        self.server.set_succeeded(MoveBaseResult(), 'mock: reached')
        say('RESULT', gid, 'SUCCEEDED')


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--start', default='0,0')
    ap.add_argument('--goal-time', type=float, default=0.3)
    ap.add_argument('--abort-first', type=int, default=0)
    a = ap.parse_args(rospy.myargv(sys.argv)[1:])
    start = tuple(float(v) for v in a.start.split(','))
    rospy.init_node('move_base', disable_signals=True)
    MockMoveBase(start, a.goal_time, a.abort_first)
    say('READY')
    rospy.spin()


if __name__ == '__main__':
    main()
