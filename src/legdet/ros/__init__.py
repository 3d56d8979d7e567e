"""ROS adapters: thin nodes over detection and tracking (rospy is imported only here)."""
