"""Reads scan2twin's exports with third-party readers and checks them against layout.json.

Usage: check.py LAYOUT.json XLSX GLB
Prints one line per check; exits non-zero with a message on the first failure.
"""
import json
import sys

import numpy as np
import openpyxl
import trimesh


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


layout_path, xlsx_path, glb_path = sys.argv[1:4]
placements = json.load(open(layout_path))["placements"]

# visTABLE: millimetres matching layout.json.
wb = openpyxl.load_workbook(xlsx_path)
if wb.sheetnames != ["Layout", "KPIs"]:
    fail(f"sheets {wb.sheetnames}")
rows = list(wb["Layout"].iter_rows(values_only=True))
header = list(rows[0])
for col in ["X [mm]", "Y [mm]", "Z [mm]", "Rotation [°]", "Length [mm]", "Width [mm]", "Height [mm]", "Volume [m³]", "Name", "Surface type", "Layer", "Colour"]:
    if col not in header:
        fail(f"no column {col!r} in {header}")
if len(rows) - 1 != len(placements):
    fail(f"{len(rows) - 1} rows for {len(placements)} facilities")
at = {name: i for i, name in enumerate(header)}
for row, p in zip(rows[1:], placements):
    if row[at["ID"]] != p["facility"] or row[at["Model"]] != p["model"]:
        fail(f"row {row[:3]} is not {p['facility']} {p['model']}")
    for k, axis in enumerate("XYZ"):
        if abs(row[at[f"{axis} [mm]"]] - p["position_mm"][k]) > 1e-6:
            fail(f"{p['facility']} {axis}: {row[at[f'{axis} [mm]']]} != {p['position_mm'][k]} mm")
    for k, name in enumerate(["Length", "Width", "Height"]):
        if abs(row[at[f"{name} [mm]"]] - 1000 * p["extent_m"][k]) > 1e-6:
            fail(f"{p['facility']} {name} is not in millimetres")
    if abs(row[at["Rotation [°]"]] - p["yaw_deg"]) > 1e-9:
        fail(f"{p['facility']} rotation")
kpi_names = [r[0] for r in wb["KPIs"].iter_rows(values_only=True)]
if "Floor utilisation" not in kpi_names or "Minimum clearance" not in kpi_names:
    fail(f"KPI sheet holds {kpi_names}")
print(f"xlsx: {len(placements)} rows in mm match layout.json")

# glTF: one node per facility at its position, z-up turned y-up.
scene = trimesh.load(glb_path, force="scene")
for p in placements:
    fid = p["facility"]
    if fid not in scene.graph.nodes:
        fail(f"no node {fid} in {sorted(scene.graph.nodes)}")
    transform, geometry = scene.graph[fid]
    if geometry is None:
        fail(f"node {fid} has no mesh")
    x, y, z = (v / 1000.0 for v in p["position_mm"])
    if not np.allclose(transform[:3, 3], [x, z, -y], atol=1e-4):
        fail(f"{fid} at {transform[:3, 3]}, expected {[x, z, -y]} (y-up)")
facility_nodes = [n for n in scene.graph.nodes_geometry if n.startswith("F-")]
if len(facility_nodes) != len(placements):
    fail(f"{len(facility_nodes)} facility nodes with geometry for {len(placements)} facilities")
print(f"glb: {len(facility_nodes)} facility nodes at their y-up positions, {len(scene.geometry)} meshes")
