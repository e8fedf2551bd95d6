# One stride's action (paper Section IV-A): per leg, the foot trajectory in polar
# coordinates around the hip in the leg's sagittal plane, and the stride frequency.
# Legs in the fixed order LF, RF, LH, RH (left fore, right fore, left hind, right hind).

uint8 LF=0
uint8 RF=1
uint8 LH=2
uint8 RH=3

std_msgs/Header header
uint32 stride_index        # stride this action is meant for
float64[4] rho             # [m] radius shortening at mid-swing (foot lift)
float64[4] theta           # [rad] sweep half-amplitude around the neutral angle (step length)
float64[4] frequency       # [Hz] stride frequency f'
