//! Recognition (stub).
use crate::{filter::Candidate, Detection, DetectorConfig, GrayView};
/// Recognizer.
#[derive(Debug, Default)]
pub struct Recognizer {}
impl Recognizer {
    /// Recognize.
    pub fn recognize(
        &mut self,
        _f: &GrayView<'_>,
        _c: &[Candidate],
        _cfg: &DetectorConfig,
    ) -> Option<Detection> {
        None
    }
}
