//! Labeling (stub).
use crate::threshold::BitImage;
/// Blob.
#[derive(Debug, Clone, Copy)]
pub struct Blob {}
/// Labeler.
#[derive(Debug, Default)]
pub struct Labeler {
    blobs: Vec<Blob>,
}
impl Labeler {
    /// Label.
    pub fn label(&mut self, _b: &BitImage) {}
    /// Runs.
    pub fn run_count(&self) -> usize {
        0
    }
    /// Blobs.
    pub fn blobs(&self) -> &[Blob] {
        &self.blobs
    }
}
