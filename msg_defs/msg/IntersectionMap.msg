# Geometry of the intersections one roadside unit serves. Published once, latched.
std_msgs/Header header
Approach[] approaches
