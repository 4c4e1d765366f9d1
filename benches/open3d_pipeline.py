#!/usr/bin/env python3
"""The paper's pipeline in Open3D, as the baseline scan2twin's registration is measured against.

Per region: crop the scan to the region box; for every candidate model, FPFH features on
voxel-downsampled clouds, RANSAC on feature correspondences (100 000 iterations, as in the
Open3D global-registration tutorial the paper follows), point-to-plane ICP; the candidate
with the lowest MSE wins. Prints one JSON object with per-region results and the total time.

Usage: open3d_pipeline.py JOB.json
JOB.json: {"scan": "scan.ply", "voxel_m": 0.05, "seed": 1,
           "regions": [{"id": "R1", "min": [..], "max": [..],
                        "candidates": [{"model": "name", "samples": "model.ply"}]}]}
"""
import json
import sys
import time

import numpy as np
import open3d as o3d


def preprocess(pcd, voxel):
    down = pcd.voxel_down_sample(voxel)
    down.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=voxel * 2, max_nn=30))
    fpfh = o3d.pipelines.registration.compute_fpfh_feature(
        down, o3d.geometry.KDTreeSearchParamHybrid(radius=voxel * 5, max_nn=100))
    return down, fpfh


def register(model, crop, voxel):
    src, src_f = preprocess(model, voxel)
    dst, dst_f = preprocess(crop, voxel)
    dist = voxel * 1.5
    reg = o3d.pipelines.registration
    coarse = reg.registration_ransac_based_on_feature_matching(
        src, dst, src_f, dst_f, True, dist,
        reg.TransformationEstimationPointToPoint(False), 3,
        [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9), reg.CorrespondenceCheckerBasedOnDistance(dist)],
        reg.RANSACConvergenceCriteria(100000, 0.999))
    fine_voxel = voxel / 2
    src_fine = model.voxel_down_sample(fine_voxel)
    dst_fine = crop.voxel_down_sample(fine_voxel)
    for p in (src_fine, dst_fine):
        p.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=fine_voxel * 3, max_nn=30))
    fine = reg.registration_icp(src_fine, dst_fine, voxel * 0.4, coarse.transformation,
                                reg.TransformationEstimationPointToPlane())
    return fine


def main():
    job = json.load(open(sys.argv[1]))
    o3d.utility.random.seed(job.get("seed", 1))
    scan = o3d.io.read_point_cloud(job["scan"])
    voxel = job.get("voxel_m", 0.05)
    started = time.perf_counter()
    results = []
    for region in job["regions"]:
        lo = np.minimum(region["min"], region["max"])
        hi = np.maximum(region["min"], region["max"])
        crop = scan.crop(o3d.geometry.AxisAlignedBoundingBox(lo, hi))
        best = None
        for cand in region["candidates"]:
            model = o3d.io.read_point_cloud(cand["samples"])
            fit = register(model, crop, voxel)
            mse = fit.inlier_rmse ** 2 if fit.fitness > 0 else float("inf")
            if best is None or mse < best["mse"]:
                best = {"model": cand["model"], "mse": mse, "fitness": fit.fitness,
                        "world_from_model": np.asarray(fit.transformation).tolist()}
        results.append({"id": region["id"], **(best or {})})
    print(json.dumps({"seconds": time.perf_counter() - started, "regions": results}))


if __name__ == "__main__":
    main()
