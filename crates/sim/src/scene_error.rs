//! What is wrong with a scene: the error of parsing and validating a scene
//! file ([`SceneError`], naming the field) and of a mesh the ray caster cannot
//! use ([`MeshError`]). It sits below `scene` and `scanner_params`, which both
//! report through it.

/// Everything wrong with a scene, naming the field.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("scene file is not valid JSON for a scene: {0}")]
    Json(#[from] serde_json::Error),
    #[error("{field}: {detail}")]
    Invalid { field: String, detail: String },
    #[error("placements: model {model:?} could not be loaded: {source}")]
    Model {
        model: String,
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

/// A [`SceneError::Invalid`] for `field`.
pub(crate) fn invalid(field: impl Into<String>, detail: impl Into<String>) -> SceneError {
    SceneError::Invalid {
        field: field.into(),
        detail: detail.into(),
    }
}

/// Why a mesh cannot be ray cast.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MeshError {
    #[error("has no triangles")]
    NoTriangles,
    #[error("vertex {0} is not finite")]
    NonFiniteVertex(usize),
    #[error("triangle {triangle} indexes past the {vertices} vertices")]
    IndexPastEnd { triangle: usize, vertices: u32 },
}
