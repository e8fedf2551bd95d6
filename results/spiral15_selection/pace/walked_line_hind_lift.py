# scratch measurement (results/spiral15_selection.md, "The hind feet's lift"): walked_line with the
# hind legs' (LH, RH) lift rho of every action multiplied by argv[1], clipped to the physical limit
# of config/action_bounds.yaml (30 mm); the front legs, the sweeps and the frequencies as the policy says
#   python results/spiral15_selection/pace/walked_line_hind_lift.py SCALE --policy P --terrain SPEC --episodes N
import sys

import numpy as np

from nermo_policy.decoder import ActionBounds

scale = float(sys.argv[1])
HIND_RHO = [2, 3]                        # the action's order: rho LF, RF, LH, RH, then theta, then frequency
_to_physical = ActionBounds.to_physical


def hind_lifted(self, normalised):
    p = np.array(_to_physical(self, normalised))
    limit = (self.limit_high if self.limit_high is not None else self.high)[HIND_RHO]
    p[HIND_RHO] = np.minimum(p[HIND_RHO] * scale, limit)
    return p


ActionBounds.to_physical = hind_lifted
from nermo_policy.walked_line import main  # noqa: E402
sys.exit(main(sys.argv[2:]))
