# scratch: the spiral's helix with 0.5 mm risers, below the terrain parser's 5 mm floor, through
# walked_line or climb_contacts. The script lowers the floor for its own process and names the
# terrain itself (the spiral's defaults with step_height 0.0005), so no spec outside the parser's
# range is written anywhere else in the repository.
#   python results/spiral15_selection/pace/flat_helix.py walked_line|climb_contacts --policy P --episodes N
import sys
import nermo_sim.terrain as T
RISER_M = 0.0005
default, low, high, meaning = T.TERRAINS["spiral"]["step_height"]
T.TERRAINS["spiral"]["step_height"] = (default, RISER_M, high, meaning)
if len(sys.argv) < 2 or sys.argv[1] not in ("walked_line", "climb_contacts"):
    sys.exit("usage: flat_helix.py walked_line|climb_contacts --policy P --episodes N (the terrain is set here)")
if "--terrain" in sys.argv:
    sys.exit("flat_helix.py sets the terrain itself (the spiral with 0.5 mm risers); leave --terrain out")
tool, args = sys.argv[1], sys.argv[2:] + ["--terrain", f"spiral:step_height={RISER_M}"]
if tool == "walked_line":
    from nermo_policy.walked_line import main
else:
    from nermo_policy.climb_contacts import main
sys.exit(main(args))
