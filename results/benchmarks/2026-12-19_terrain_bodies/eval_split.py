"""scratch: ./nermo eval with every terrain box on its own static body (argv[1] = 'split' or 'asis')."""
import sys, xml.etree.ElementTree as ET
import nermo_sim.simulation as S
_build = S.build_mjcf
def split_build(terrain, d):
    root = ET.fromstring(_build(terrain, d))
    wb = root.find("worldbody")
    n = 0
    for i, g in enumerate(list(wb)):
        if g.tag == "geom" and g.get("type", "sphere") != "plane":
            wb.remove(g); b = ET.Element("body", {"name": f"terrain_body_{n}"}); b.append(g); wb.insert(i, b); n += 1
    return ET.tostring(root, encoding="unicode")
if sys.argv[1] == "split":
    S.build_mjcf = split_build
from nermo_cli.__main__ import main
sys.exit(main(sys.argv[2:]))
