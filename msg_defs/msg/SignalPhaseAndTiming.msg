# SPaT of one intersection. Published latched (transient local) and on every change or at 10 Hz.
std_msgs/Header header
uint16 intersection_id
MovementState[] movements
