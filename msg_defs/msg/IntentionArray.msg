std_msgs/Header header
string model_version
Intention[] intentions
