# scratch measurement (results/spiral15_selection.md, "Where the climb's pace goes"): walked_line with the
# policy's gait replaced by argv[1] (and the parser's 5 mm floor for spiral risers lowered to 0.5 mm)
#   python results/spiral15_selection/pace/walked_line_in_gait.py GAIT --policy P --terrain SPEC --episodes N
import sys
import nermo_sim.terrain as T
d, lo, hi, m = T.TERRAINS["spiral"]["step_height"]
T.TERRAINS["spiral"]["step_height"] = (d, 0.0005, hi, m)
import nermo_policy.policy_io as io
gait = sys.argv[1]
io.config_gait = lambda cfg: gait
from nermo_policy.walked_line import main
sys.exit(main(sys.argv[2:]))
