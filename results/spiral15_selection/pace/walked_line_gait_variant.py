# scratch measurement (results/spiral15_selection.md, "Longer strides, earlier lifts"): walked_line
# with the policy's gait replaced by a variant of it (decoder.gait_variant), e.g.
#   python results/spiral15_selection/pace/walked_line_gait_variant.py walk_step_surge lift=0.25/0.15 surge=0.12 -- --policy P --terrain SPEC --episodes N
import sys
import nermo_policy.policy_io as io
from nermo_policy.decoder import gait_variant
split = sys.argv.index("--")
base, changes = sys.argv[1], dict(a.split("=") for a in sys.argv[2:split])
kw = {}
if "lift" in changes:
    kw["lift_profile"] = tuple(float(v) for v in changes["lift"].split("/"))
if "surge" in changes:
    kw["surge"] = float(changes["surge"])
if "duty" in changes:
    kw["duty"] = float(changes["duty"])
gait = gait_variant(base, **kw)
print(f"gait: {gait.name}")
io.config_gait = lambda cfg: gait
from nermo_policy.walked_line import main
sys.exit(main(sys.argv[split + 1:]))
