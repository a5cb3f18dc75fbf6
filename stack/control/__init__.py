"""Route following: the heading PID and the inverse-kinematics controller of the
reference system, over fleet arrays, and the routes' waypoint bookkeeping."""
