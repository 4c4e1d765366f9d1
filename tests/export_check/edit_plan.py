"""Edits an exported plan the way a planner would, with the format's own library:
openpyxl for the visTABLE XLSX, ezdxf for the DXF, plain JSON for layout.json.

Usage: edit_plan.py IN OUT EDITS.json
  EDITS.json: {"move": {"F-0002": [dx_mm, dy_mm, drot_deg], …}, "delete": ["F-0006"]}
Moves the named facilities' model origins by (dx, dy) millimetres and turns them
by drot degrees, deletes the others named; writes OUT in IN's format.
"""
import json
import math
import sys

src, dst, edits_path = sys.argv[1:4]
edits = json.load(open(edits_path))
move, delete = edits.get("move", {}), set(edits.get("delete", []))
done = set()


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


if src.endswith(".xlsx"):
    import openpyxl

    wb = openpyxl.load_workbook(src)
    ws = wb["Layout"]
    header = [c.value for c in ws[1]]
    col = {name: header.index(name) + 1 for name in ["ID", "X [mm]", "Y [mm]", "Rotation [°]"]}
    for row in range(ws.max_row, 1, -1):
        fid = ws.cell(row, col["ID"]).value
        if fid in delete:
            ws.delete_rows(row)
            done.add(fid)
        elif fid in move:
            dx, dy, dr = move[fid]
            for name, d in [("X [mm]", dx), ("Y [mm]", dy), ("Rotation [°]", dr)]:
                c = ws.cell(row, col[name])
                c.value = c.value + d
            done.add(fid)
    wb.save(dst)
elif src.endswith(".dxf"):
    import ezdxf

    doc = ezdxf.readfile(src)
    msp = doc.modelspace()
    for e in list(msp.query("INSERT")):
        ids = [v for code, v in e.get_xdata("SCAN2TWIN") if code == 1000] if e.has_xdata("SCAN2TWIN") else []
        fid = ids[0] if ids else None
        if fid in delete:
            msp.delete_entity(e)
            done.add(fid)
        elif fid in move:
            dx, dy, dr = move[fid]
            x, y, z = e.dxf.insert
            e.dxf.insert = (x + dx, y + dy, z)
            e.dxf.rotation = e.dxf.rotation + dr
            done.add(fid)
    doc.saveas(dst)
elif src.endswith(".json"):
    layout = json.load(open(src))
    kept = []
    for p in layout["placements"]:
        fid = p["facility"]
        if fid in delete:
            done.add(fid)
            continue
        if fid in move:
            dx, dy, dr = move[fid]
            m = p["world_from_model"]
            c, s = math.cos(math.radians(dr)), math.sin(math.radians(dr))
            rot = [[c * m[0][k] - s * m[1][k] for k in range(3)], [s * m[0][k] + c * m[1][k] for k in range(3)], m[2][:3]]
            for r in range(3):
                m[r][:3] = rot[r]
            m[0][3] += dx / 1000.0
            m[1][3] += dy / 1000.0
            p["position_mm"] = [m[0][3] * 1000.0, m[1][3] * 1000.0, m[2][3] * 1000.0]
            p["yaw_deg"] = math.degrees(math.atan2(m[1][0], m[0][0]))
            done.add(fid)
        kept.append(p)
    layout["placements"] = kept
    json.dump(layout, open(dst, "w"), indent=1)
else:
    fail(f"{src}: not .xlsx, .dxf or .json")
missing = (set(move) | delete) - done
if missing:
    fail(f"{src}: no facility {sorted(missing)}")
print(f"edited {src} → {dst}: moved {sorted(set(move) & done)}, deleted {sorted(delete & done)}")
