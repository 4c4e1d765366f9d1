//! A cloud made ready for registration: downsampled, with its KD-tree, normals
//! and curvature, built once and reused by ICP, RANSAC scoring and every
//! candidate model ("build each KD-tree once", DESIGN.md).
//!
//! A [`Pyramid`] holds one prepared cloud per voxel size of a coarse-to-fine
//! schedule, so a library model can be prepared once and aligned many times.

use scan2twin_geom::cloud::kdtree::KdTree;
use scan2twin_geom::cloud::normals::{self, NormalParams};
use scan2twin_geom::cloud::voxel::{self, VoxelParams};

/// How to prepare one level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrepareParams {
    /// Voxel size for downsampling, metres; 0 keeps every point. Default 0.05.
    pub voxel_m: f32,
    /// Grid shift in voxels (see [`VoxelParams::grid_offset_voxels`]). Default 0.5.
    pub grid_offset_voxels: f32,
    /// Normal estimation (k neighbours, viewpoint). Default: k = 10, no viewpoint.
    pub normals: NormalParams,
}

impl Default for PrepareParams {
    fn default() -> Self {
        PrepareParams {
            voxel_m: 0.05,
            grid_offset_voxels: 0.5,
            normals: NormalParams::default(),
        }
    }
}

/// Downsampled points with their KD-tree, normals and surface variation.
#[derive(Debug)]
pub struct PreparedCloud {
    pub points: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    /// Surface variation per point, 0 on planes (see [`normals::LocalShape::curvature`]);
    /// empty when the normals were given rather than estimated.
    pub curvature: Vec<f32>,
    pub tree: KdTree,
    /// The voxel size this level was made with, metres.
    pub voxel_m: f32,
}

impl PreparedCloud {
    /// Downsamples `points` (local coordinates) and estimates normals. Normals
    /// given with the input are averaged per voxel and kept instead of re-estimated.
    pub fn new(
        points: &[[f32; 3]],
        given_normals: Option<&[[f32; 3]]>,
        params: &PrepareParams,
    ) -> Self {
        let vp = VoxelParams {
            voxel_m: params.voxel_m,
            grid_offset_voxels: params.grid_offset_voxels,
        };
        let d = voxel::downsample(points, given_normals, &vp);
        let tree = KdTree::build(&d.points);
        // Given normals (a mesh's triangle normals) are better than estimated ones and
        // save the k-nearest search, which dominates preparing a large model.
        let (normals, curvature) = match d.normals {
            Some(n) => (n, Vec::new()),
            None => {
                let shape = normals::estimate(&d.points, &tree, &params.normals);
                (shape.normals, shape.curvature)
            }
        };
        PreparedCloud {
            points: d.points,
            normals,
            curvature,
            tree,
            voxel_m: params.voxel_m,
        }
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// At most `max_points` of the points, evenly strided, for use as an ICP
    /// source (a source's own tree is never searched, so it is left empty).
    pub fn strided_source(&self, max_points: usize) -> PreparedCloud {
        let stride = stride_for(self.len(), max_points);
        let pick = |v: &Vec<[f32; 3]>| v.iter().step_by(stride).copied().collect::<Vec<_>>();
        PreparedCloud {
            points: pick(&self.points),
            normals: pick(&self.normals),
            curvature: self.curvature.iter().step_by(stride).copied().collect(),
            tree: KdTree::build(&[]),
            voxel_m: self.voxel_m,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

/// The step that picks at most `max_points` of `len` points evenly (1 for
/// every point), as [`PreparedCloud::strided_source`] picks ICP's source.
pub fn stride_for(len: usize, max_points: usize) -> usize {
    len.div_ceil(max_points.max(1)).max(1)
}

/// One level as ICP reads a region's: at most `source_points` of the level
/// (evenly strided, as [`PreparedCloud::strided_source`] picks them) with
/// their normals, and the whole level's points and KD-tree without normals
/// (what scoring searches). The normals are estimated from the whole level's
/// neighbourhoods, so they are those of preparing the whole level and striding
/// it, at a fraction of the cost: a machine's fine level holds tens of
/// thousands of points, its ICP source three thousand.
pub fn strided_level(
    points: &[[f32; 3]],
    voxel_m: f32,
    source_points: usize,
    params: &PrepareParams,
) -> (PreparedCloud, PreparedCloud) {
    let whole = whole_level(points, voxel_m, params.grid_offset_voxels);
    let stride = whole.len().div_ceil(source_points.max(1)).max(1);
    let picked: Vec<[f32; 3]> = whole.points.iter().step_by(stride).copied().collect();
    let shape = normals::estimate(&picked, &whole.tree, &params.normals);
    let source = PreparedCloud {
        points: picked,
        normals: shape.normals,
        curvature: shape.curvature,
        tree: KdTree::build(&[]),
        voxel_m,
    };
    (source, whole)
}

/// `points` downsampled at `voxel_m` with their KD-tree, without normals:
/// what a region's scores search ([`strided_level`]'s whole level).
pub fn whole_level(points: &[[f32; 3]], voxel_m: f32, grid_offset_voxels: f32) -> PreparedCloud {
    let vp = VoxelParams {
        voxel_m,
        grid_offset_voxels,
    };
    let down = voxel::downsample(points, None, &vp).points;
    PreparedCloud {
        tree: KdTree::build(&down),
        points: down,
        normals: Vec::new(),
        curvature: Vec::new(),
        voxel_m,
    }
}

/// One [`PreparedCloud`] per voxel size, coarsest first.
#[derive(Debug)]
pub struct Pyramid {
    pub levels: Vec<PreparedCloud>,
}

impl Pyramid {
    /// Prepares `points` at each of `voxel_sizes_m` (in the given order).
    pub fn build(
        points: &[[f32; 3]],
        given_normals: Option<&[[f32; 3]]>,
        voxel_sizes_m: &[f32],
        params: &PrepareParams,
    ) -> Self {
        let levels = voxel_sizes_m
            .iter()
            .map(|&voxel_m| {
                PreparedCloud::new(points, given_normals, &PrepareParams { voxel_m, ..*params })
            })
            .collect();
        Pyramid { levels }
    }
}

/// Voxel sizes of a coarse-to-fine schedule, chosen by object size so that a
/// 4 m machine and a 25 cm carton both get a few thousand points per level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Levels {
    /// Coarse, middle, fine voxel sizes (m).
    pub voxels_m: [f32; 3],
    /// The ladder index, used as a cache key.
    pub key: u8,
}

impl Levels {
    /// For an object with diagonal `diagonal_m`: the coarse voxel is about
    /// diagonal / 40 on the ladder the library samples models for.
    pub fn for_size(diagonal_m: f64) -> Levels {
        let (coarse, key) = scan2twin_geom::model::samples::coarse_voxel_m(diagonal_m);
        let c = coarse as f32;
        Levels {
            voxels_m: [c, c / 2.0, c / 5.0],
            key,
        }
    }

    /// The levels at ladder index `key` (0 = 0.1 m coarse voxels, each next
    /// one half of it, up to 6).
    pub fn at_key(key: u8) -> Levels {
        Levels::for_size(4.0 * 1.01 / f64::powi(2.0, key.min(6) as i32))
    }

    /// The levels an object of diagonal `diagonal_m` is stored at: its own,
    /// and one step coarser and finer (a region seen larger, with clutter, or
    /// smaller, seen in part, is prepared at those), without duplicates.
    pub fn stored_for_size(diagonal_m: f64) -> Vec<Levels> {
        let own = Levels::for_size(diagonal_m).key;
        (own.saturating_sub(1)..=(own + 1).min(6))
            .map(Levels::at_key)
            .collect()
    }
}
