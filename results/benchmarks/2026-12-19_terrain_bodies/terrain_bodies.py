"""scratch: the one transform both scripts here measure: every terrain geom but the ground plane
moved from MuJoCo's world body onto a static body of its own (the geom and its order unchanged)."""
import xml.etree.ElementTree as ET


def split_terrain_geoms(xml: str) -> tuple[str, int]:
    """(the MJCF with each non-plane worldbody geom wrapped in a body, how many were moved)."""
    root = ET.fromstring(xml)
    wb = root.find("worldbody")
    moved = 0
    for i, g in enumerate(list(wb)):
        if g.tag == "geom" and g.get("type", "sphere") != "plane":
            wb.remove(g)
            b = ET.Element("body", {"name": f"terrain_body_{moved}"})
            b.append(g)
            wb.insert(i, b)
            moved += 1
    return ET.tostring(root, encoding="unicode"), moved
