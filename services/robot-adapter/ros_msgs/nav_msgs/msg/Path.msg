Header header
geometry_msgs/PoseStamped[] poses
