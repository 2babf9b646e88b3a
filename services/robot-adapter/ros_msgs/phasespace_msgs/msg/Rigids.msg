std_msgs/Header header
Rigid[] rigids
