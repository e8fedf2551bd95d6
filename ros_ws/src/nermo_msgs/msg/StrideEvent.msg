# Published by the decoder's gait clock at each stride boundary.

std_msgs/Header header     # stamp = start of the new stride
uint32 stride_index        # index of the stride that starts now
float64 period             # [s] planned duration of the new stride
float64 previous_start     # [s] start time (sim clock) of the stride that just ended
FootPolarAction action     # the action in force for the new stride
