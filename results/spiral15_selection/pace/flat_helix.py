# scratch: the spiral's helix with 0.5 mm risers (below the parser's 5 mm floor), through walked_line / climb_contacts
import sys
import nermo_sim.terrain as T
d, lo, hi, m = T.TERRAINS["spiral"]["step_height"]
T.TERRAINS["spiral"]["step_height"] = (d, 0.0005, hi, m)
tool = sys.argv[1]
if tool == "walked_line":
    from nermo_policy.walked_line import main
else:
    from nermo_policy.climb_contacts import main
sys.exit(main(sys.argv[2:]))
