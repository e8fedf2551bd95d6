"""scratch: ./nermo eval with every terrain box on its own static body (argv[1] = 'split' or 'asis')."""
import sys
import nermo_sim.simulation as S
from terrain_bodies import split_terrain_geoms   # this folder (on sys.path as the script's own)
_build = S.build_mjcf
if sys.argv[1] == "split":
    S.build_mjcf = lambda terrain, d: split_terrain_geoms(_build(terrain, d))[0]
from nermo_cli.__main__ import main
sys.exit(main(sys.argv[2:]))
