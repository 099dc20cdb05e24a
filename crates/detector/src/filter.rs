//! Filters (stub).
use crate::{label::Blob, threshold::Thresholder, DetectorConfig, GrayView};
/// Candidate.
#[derive(Debug, Clone, Copy)]
pub struct Candidate {}
/// Filter.
#[derive(Debug)]
pub struct CandidateFilter {}
impl CandidateFilter {
    /// New.
    pub fn new(_c: &DetectorConfig) -> Self {
        Self {}
    }
    /// Select.
    pub fn select(
        &mut self,
        _f: &GrayView<'_>,
        _b: &[Blob],
        _t: &Thresholder,
        _out: &mut Vec<Candidate>,
    ) {
    }
}
