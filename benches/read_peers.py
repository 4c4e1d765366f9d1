"""Times the reader a user would otherwise pick on one scan file, best of 3.

usage: read_peers.py FORMAT FILE, FORMAT one of
  e57  pye57 (libE57Format): every scan, read + transform by its pose, with intensity
  las  laspy: read, then the scaled x, y, z and intensity arrays
  laz  laspy with the lazrs backend (parallel when lazrs offers it), same arrays
  ply  Open3D read_point_cloud

Prints "<seconds> <points>" on stdout. Exits 2 (with the reason on stderr) when
the module is not installed, so the Rust bench reports the peer as missing.
"""
import sys
import time


def e57(path):
    import pye57  # noqa: PLC0415 (optional dependency)

    def run():
        f = pye57.E57(path)
        n = 0
        for i in range(f.scan_count):
            d = f.read_scan(i, intensity=True, transform=True, ignore_missing_fields=True)
            n += len(d["cartesianX"])
        return n

    return run


def las(path, laz=False):
    import laspy  # noqa: PLC0415
    import numpy as np  # noqa: PLC0415

    backend = None
    if laz:
        import lazrs  # noqa: F401, PLC0415

        backends = [b for b in laspy.LazBackend.detect_available() if "Lazrs" in b.name]
        backend = backends[0] if backends else None
        if backend is None:
            raise ImportError("laspy finds no lazrs backend")

    def run():
        f = laspy.read(path, laz_backend=backend) if backend else laspy.read(path)
        xyz = np.vstack((f.x, f.y, f.z))
        intensity = np.asarray(f.intensity)
        return xyz.shape[1] + 0 * len(intensity)

    return run


def ply(path):
    import open3d as o3d  # noqa: PLC0415

    def run():
        return len(o3d.io.read_point_cloud(path).points)

    return run


def main() -> int:
    if len(sys.argv) != 3:
        print("usage: read_peers.py e57|las|laz|ply FILE", file=sys.stderr)
        return 1
    fmt, path = sys.argv[1], sys.argv[2]
    try:
        run = {
            "e57": lambda: e57(path),
            "las": lambda: las(path),
            "laz": lambda: las(path, laz=True),
            "ply": lambda: ply(path),
        }[fmt]()
    except Exception as e:  # ImportError, or a missing shared library behind it
        print(f"{fmt} peer unavailable: {e}", file=sys.stderr)
        return 2
    best = float("inf")
    points = 0
    for _ in range(3):
        start = time.perf_counter()
        points = run()
        best = min(best, time.perf_counter() - start)
    print(f"{best:.6f} {points}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
