"""Times Open3D's read_point_cloud on one file, best of 3.

Prints "<seconds> <points>" on stdout. Exits 2 (with the reason on stderr)
when Open3D is not installed (pip package `open3d-cpu`), so the Rust bench
can report that and continue.
"""
import sys
import time


def main() -> int:
    if len(sys.argv) != 2:
        print("usage: open3d_read.py FILE", file=sys.stderr)
        return 1
    try:
        import open3d as o3d  # noqa: PLC0415 (optional dependency)
    except Exception as e:  # ImportError, or a missing shared library behind it
        print(f"open3d unavailable: {e}", file=sys.stderr)
        return 2
    best = float("inf")
    points = 0
    for _ in range(3):
        start = time.perf_counter()
        cloud = o3d.io.read_point_cloud(sys.argv[1])
        best = min(best, time.perf_counter() - start)
        points = len(cloud.points)
    print(f"{best:.6f} {points}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
