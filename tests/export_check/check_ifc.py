"""Reads scan2twin's IFC export with IfcOpenShell and checks it against layout.json.

Usage: check_ifc.py LAYOUT.json FILE.ifc MODELS.json UNIT MAX_TRIANGLES
  MODELS.json: `scan2twin library list --json` (bounds and attributes per model)
  UNIT: mm or m, the configured [export] ifc_unit
Prints one line per check; exits non-zero with a message on the first failure.
"""
import json
import math
import sys

import ifcopenshell
import ifcopenshell.geom
import ifcopenshell.util.element
import ifcopenshell.util.placement
import ifcopenshell.validate
import numpy as np


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


layout_path, ifc_path, models_path, unit, max_triangles = sys.argv[1:6]
layout = json.load(open(layout_path))
placements = layout["placements"]
models = {m["name"]: m for m in json.load(open(models_path))}
per_m = {"mm": 1000.0, "m": 1.0}[unit]
max_triangles = int(max_triangles)

f = ifcopenshell.open(ifc_path)
if f.schema != "IFC4":
    fail(f"schema {f.schema}")

# Schema validation: attribute types and counts, inverses; and the EXPRESS where
# rules when IfcOpenShell's rule runner can work (it needs pytest installed).
try:
    import _pytest  # noqa: F401

    passes = (False, True)
except ImportError:
    passes = (False,)
for rules in passes:
    logger = ifcopenshell.validate.json_logger()
    ifcopenshell.validate.validate(f, logger, express_rules=rules)
    if logger.statements:
        fail(f"validate(express_rules={rules}): {len(logger.statements)} problems, first {logger.statements[:3]}")
said = "with the EXPRESS where rules" if len(passes) == 2 else "schema only: EXPRESS rules need pytest"
print(f"ifc: IfcOpenShell {ifcopenshell.version} validates it against IFC4 ({said}): no errors")

units = f.by_type("IfcSIUnit")
length = [u for u in units if u.UnitType == "LENGTHUNIT"][0]
if (length.Prefix == "MILLI") != (unit == "mm"):
    fail(f"length unit {length.Prefix} {length.Name}, configured {unit}")

project = f.by_type("IfcProject")[0]
site = project.IsDecomposedBy[0].RelatedObjects[0]
building = site.IsDecomposedBy[0].RelatedObjects[0]
storey = building.IsDecomposedBy[0].RelatedObjects[0]
if [e.is_a() for e in (site, building, storey)] != ["IfcSite", "IfcBuilding", "IfcBuildingStorey"]:
    fail("spatial structure is not project → site → building → storey")
contained = storey.ContainsElements[0].RelatedElements
elements = {e.Tag: e for e in f.by_type("IfcElement")}
if len(elements) != len(placements) or len(contained) != len(placements):
    fail(f"{len(elements)} elements ({len(contained)} in the storey) for {len(placements)} facilities")


def expected_class(p):
    if p["status"] == "dummy":
        return "IfcBuildingElementProxy"
    return models.get(p["model"], {}).get("attributes", {}).get("ifc_class", "IfcBuildingElementProxy")


settings = ifcopenshell.geom.settings()
worst_mm, worst_deg, worst_bbox = 0.0, 0.0, 0.0
types = set()
for p in placements:
    fid = p["facility"]
    e = elements.get(fid)
    if e is None:
        fail(f"no element tagged {fid}")
    if e.is_a() != expected_class(p):
        fail(f"{fid} is {e.is_a()}, expected {expected_class(p)}")
    # Placement: world_from_model, translation in file units.
    m = np.array(ifcopenshell.util.placement.get_local_placement(e.ObjectPlacement))
    want = np.array(p["world_from_model"], dtype=float)
    d_mm = np.linalg.norm(m[:3, 3] / per_m - want[:3, 3]) * 1000.0
    r = m[:3, :3].T @ want[:3, :3]
    d_deg = math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(r) - 1.0) / 2.0))))
    worst_mm, worst_deg = max(worst_mm, d_mm), max(worst_deg, d_deg)
    if d_mm > 1.0 or d_deg > 0.01:
        fail(f"{fid} placed {d_mm:.3f} mm / {d_deg:.4f}° from world_from_model")
    # The property set.
    pset = ifcopenshell.util.element.get_psets(e).get("Pset_Scan2twin")
    if pset is None:
        fail(f"{fid} has no Pset_Scan2twin")
    for key, value in [("FacilityId", fid), ("Model", p["model"]), ("Status", p["status"]),
                       ("Confirmed", p.get("confirmed", False))]:
        if pset.get(key) != value:
            fail(f"{fid} Pset_Scan2twin.{key} = {pset.get(key)!r}, expected {value!r}")
    for key, name in [("Fitness", "fitness"), ("Coverage", "coverage")]:
        if abs(pset.get(key, -1) - p.get(name, 0.0)) > 1e-9:
            fail(f"{fid} Pset_Scan2twin.{key} = {pset.get(key)!r}")
    scan = layout.get("scan", {})
    for key, name in [("ScanId", "id"), ("ScanTime", "time")]:
        if scan.get(name) is not None and pset.get(key) != scan[name]:
            fail(f"{fid} Pset_Scan2twin.{key} = {pset.get(key)!r}, expected {scan[name]!r}")
    # The type: the library model, shared.
    t = ifcopenshell.util.element.get_type(e)
    if t is None or (p["status"] != "dummy" and t.Name != p["model"]):
        fail(f"{fid} is typed by {t and t.Name}, expected {p['model']}")
    types.add(t.id())
    # Geometry IfcOpenShell triangulates, in the element's frame (metres).
    shape = ifcopenshell.geom.create_shape(settings, e)
    verts = np.array(shape.geometry.verts).reshape(-1, 3)
    faces = len(shape.geometry.faces) // 3
    if faces == 0:
        fail(f"{fid}: no triangles")
    size = verts.max(axis=0) - verts.min(axis=0)
    if p["status"] == "dummy" or p["model"] not in models:
        want_size = np.array(p["extent_m"])
    else:
        b = models[p["model"]]["bounds"]
        want_size = np.array(b["max"]) - np.array(b["min"])
        if faces > max_triangles:
            fail(f"{fid}: {faces} triangles above ifc_max_triangles {max_triangles}")
    rel = np.abs(size - want_size) / np.maximum(want_size, 1e-9)
    worst_bbox = max(worst_bbox, float(rel.max()))
    if rel.max() > 0.01:
        fail(f"{fid}: bounding box {size} vs model extent {want_size}")
distinct = {p["model"] if p["status"] != "dummy" else "dummy" for p in placements}
if len(types) != len(distinct):
    fail(f"{len(types)} types for {len(distinct)} models")
print(f"ifc: {len(placements)} elements of the right class; placement within {worst_mm:.2e} mm / {worst_deg:.2e}°; "
      f"Pset_Scan2twin values; {len(types)} shared types; geometry triangulated, bbox within {100 * worst_bbox:.3f} % of the model extent")
