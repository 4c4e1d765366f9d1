//! The bytes a later step derived from a model, as the library keeps them.

/// One stored preparation of a model at one set of levels.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PreparedRow {
    /// The writer's format number: a reader of another number rebuilds.
    pub format: u32,
    /// The parameters the data was made with, as the writer spells them.
    pub params: String,
    pub data: Vec<u8>,
}
