# scratch measurement (results/spiral15_selection.md, "Longer strides"): walked_line with every
# action's sweep theta multiplied by argv[1] (the policy's theta range [0, high] widened to
# [0, high * argv[1]], so the same normalised action means a proportionally longer sweep)
#   python results/spiral15_selection/pace/walked_line_theta_scale.py SCALE --policy P --terrain SPEC --episodes N
import sys
import nermo_policy.policy_io as io
scale = float(sys.argv[1])
_bounds = io.config_action_bounds


def scaled_bounds(cfg, where="config.yaml"):
    b = _bounds(cfg, where)
    lo, hi = float(b.low[4]), float(b.high[4])
    return b.with_range({"theta": {"low": lo, "high": hi * scale}}, source=f"{where} (theta x {scale:g})")


io.config_action_bounds = scaled_bounds
from nermo_policy.walked_line import main
sys.exit(main(sys.argv[2:]))
