//! Parametric machine models the project generates itself, so the demo and the
//! tests have a model library without committing third-party CAD files.
//!
//! Each model is drawn in metres, z up, standing on z = 0 with its footprint
//! centred on the origin, and is deliberately not symmetric, so that a
//! registration can tell its yaw.

use super::primitives::{cuboid, cylinder, union};
use super::Mesh;

/// A named generated model.
#[derive(Debug, Clone)]
pub struct ParametricModel {
    pub name: &'static str,
    pub tags: &'static [&'static str],
    pub mesh: Mesh,
}

/// A 6 m belt conveyor: belt bed on legs, a drive motor on one end.
pub fn conveyor() -> Mesh {
    let (l, w, h) = (6.0, 0.8, 0.9);
    let mut parts = vec![cuboid(
        [-l / 2.0, -w / 2.0, h - 0.15],
        [l / 2.0, w / 2.0, h],
    )];
    for k in 0..4 {
        let x = -l / 2.0 + 0.2 + k as f64 * (l - 0.4) / 3.0;
        for y in [-w / 2.0 + 0.05, w / 2.0 - 0.1] {
            parts.push(cuboid([x, y, 0.0], [x + 0.05, y + 0.05, h - 0.15]));
        }
    }
    parts.push(cuboid(
        [l / 2.0 - 0.5, w / 2.0, h - 0.45],
        [l / 2.0 - 0.1, w / 2.0 + 0.3, h - 0.1],
    ));
    union(&parts)
}

/// A CNC machine tool: enclosure, a control panel on one side, a chip conveyor at the back.
pub fn machine_tool() -> Mesh {
    union(&[
        cuboid([-1.25, -0.9, 0.0], [1.25, 0.9, 2.2]),
        cuboid([1.25, -0.9, 0.9], [1.45, -0.3, 1.8]),
        cuboid([-1.0, 0.9, 0.0], [0.2, 1.5, 0.9]),
        cuboid([-0.6, -0.95, 0.9], [0.6, -0.9, 1.9]),
    ])
}

/// A pallet rack: four uprights, four shelf levels, a cross brace on one side.
pub fn rack() -> Mesh {
    let (l, w, h) = (3.0, 1.0, 2.5);
    let mut parts = Vec::new();
    for x in [-l / 2.0, l / 2.0 - 0.08] {
        for y in [-w / 2.0, w / 2.0 - 0.08] {
            parts.push(cuboid([x, y, 0.0], [x + 0.08, y + 0.08, h]));
        }
    }
    for z in [0.1, 0.8, 1.5, 2.2] {
        parts.push(cuboid(
            [-l / 2.0, -w / 2.0, z],
            [l / 2.0, w / 2.0, z + 0.05],
        ));
    }
    parts.push(cuboid([-l / 2.0, w / 2.0 - 0.03, 0.8], [0.0, w / 2.0, 1.5]));
    union(&parts)
}

/// A workbench: top, legs, a lower shelf and a drawer block under one end.
pub fn workbench() -> Mesh {
    let (l, w, h) = (2.0, 0.8, 0.9);
    let mut parts = vec![cuboid(
        [-l / 2.0, -w / 2.0, h - 0.05],
        [l / 2.0, w / 2.0, h],
    )];
    for x in [-l / 2.0, l / 2.0 - 0.06] {
        for y in [-w / 2.0, w / 2.0 - 0.06] {
            parts.push(cuboid([x, y, 0.0], [x + 0.06, y + 0.06, h - 0.05]));
        }
    }
    parts.push(cuboid([-l / 2.0, -w / 2.0, 0.15], [l / 2.0, w / 2.0, 0.18]));
    parts.push(cuboid(
        [l / 2.0 - 0.6, -w / 2.0, 0.4],
        [l / 2.0 - 0.06, w / 2.0, h - 0.05],
    ));
    union(&parts)
}

/// A robot cell: a base frame, fence panels on three sides, a robot base and arm inside.
pub fn robot_cell() -> Mesh {
    let (s, h) = (3.0, 2.0);
    let t = 0.04;
    union(&[
        cuboid([-s / 2.0, -s / 2.0, 0.0], [s / 2.0, s / 2.0, 0.1]),
        cuboid([-s / 2.0, -s / 2.0, 0.0], [s / 2.0, -s / 2.0 + t, h]),
        cuboid([-s / 2.0, s / 2.0 - t, 0.0], [s / 2.0, s / 2.0, h]),
        cuboid([-s / 2.0, -s / 2.0, 0.0], [-s / 2.0 + t, s / 2.0, h]),
        cylinder([0.3, 0.2], 0.35, 0.0, 0.6, 24),
        cuboid([0.1, 0.0, 0.6], [0.5, 0.4, 1.6]),
        cuboid([0.1, 0.0, 1.4], [1.2, 0.3, 1.6]),
    ])
}

/// The demo library: every generated model with its tags.
pub fn catalogue() -> Vec<ParametricModel> {
    vec![
        ParametricModel {
            name: "conveyor",
            tags: &["conveyor"],
            mesh: conveyor(),
        },
        ParametricModel {
            name: "machine_tool",
            tags: &["machine"],
            mesh: machine_tool(),
        },
        ParametricModel {
            name: "rack",
            tags: &["storage"],
            mesh: rack(),
        },
        ParametricModel {
            name: "workbench",
            tags: &["workplace"],
            mesh: workbench(),
        },
        ParametricModel {
            name: "robot_cell",
            tags: &["robot"],
            mesh: robot_cell(),
        },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn models_stand_on_the_floor_with_the_intended_size() {
        for m in catalogue() {
            let b = m.mesh.bounds().expect("non-empty");
            assert!(b.min[2].abs() < 1e-6, "{} floats", m.name);
            let e = b.extent();
            assert!(e.iter().all(|&v| v > 0.5 && v < 7.0), "{}: {e:?}", m.name);
        }
    }
}
