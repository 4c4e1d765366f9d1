"""Reads scan2twin's DXF export with ezdxf and checks it against layout.json.

Usage: check_dxf.py LAYOUT.json FILE.dxf
Prints one line per check; exits non-zero with a message on the first failure.
"""
import json
import sys

import ezdxf


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


layout_path, dxf_path = sys.argv[1:3]
placements = json.load(open(layout_path))["placements"]
doc = ezdxf.readfile(dxf_path)
auditor = doc.audit()
if auditor.has_errors or auditor.fixes:
    fail(f"ezdxf audit: {len(auditor.errors)} errors, {len(auditor.fixes)} fixes: {[str(e.message) for e in (auditor.errors + auditor.fixes)[:5]]}")
print(f"dxf: ezdxf {ezdxf.__version__} reads {doc.dxfversion}; audit: 0 errors, {len(auditor.fixes)} fixes")
if doc.header.get("$INSUNITS") != 4:
    fail(f"$INSUNITS {doc.header.get('$INSUNITS')}, expected 4 (mm)")

msp = doc.modelspace()
inserts = {}
for e in msp.query("INSERT"):
    data = e.get_xdata("SCAN2TWIN") if e.has_xdata("SCAN2TWIN") else []
    ids = [v for code, v in data if code == 1000]
    if not ids:
        fail(f"INSERT {e.dxf.handle} ({e.dxf.name}) carries no facility id")
    inserts[ids[0]] = e
if len(inserts) != len(placements):
    fail(f"{len(inserts)} inserts for {len(placements)} facilities")
worst_mm, worst_deg = 0.0, 0.0
for p in placements:
    fid = p["facility"]
    e = inserts.get(fid)
    if e is None:
        fail(f"no INSERT for {fid}")
    want_block = f"dummy_{fid}" if p["status"] == "dummy" else p["model"]
    if e.dxf.name != want_block:
        fail(f"{fid} inserts block {e.dxf.name}, expected {want_block}")
    block = doc.blocks.get(e.dxf.name)
    if block is None or len(block.query("LWPOLYLINE")) != 1:
        fail(f"block {e.dxf.name} has no footprint outline")
    at = e.dxf.insert
    d_mm = max(abs(at[k] - p["position_mm"][k]) for k in range(3))
    d_deg = abs((e.dxf.rotation - p["yaw_deg"] + 180.0) % 360.0 - 180.0)
    worst_mm, worst_deg = max(worst_mm, d_mm), max(worst_deg, d_deg)
    if d_mm > 1.0 or d_deg > 0.01:
        fail(f"{fid} inserted at {tuple(at)} turned {e.dxf.rotation}°, layout {p['position_mm']} {p['yaw_deg']}°")
labels = {t.dxf.text for t in msp.query("TEXT[layer=='LABELS']")}
if labels != {p["facility"] for p in placements}:
    fail(f"labels {sorted(labels)}")
layers = {l.dxf.name for l in doc.layers}
for name in ["HALL", "STRUCTURE", "LABELS"]:
    if name not in layers:
        fail(f"no layer {name} in {sorted(layers)}")
print(f"dxf: {len(inserts)} inserts at their facilities' poses (within {worst_mm:.2e} mm / {worst_deg:.2e}°), "
      f"{len(doc.blocks)} blocks, labels on LABELS, layers {sorted(layers)}")
