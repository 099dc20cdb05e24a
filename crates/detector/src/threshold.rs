//! Binarisation (stub while being written).
use crate::{DetectorConfig, GrayView};
/// Bit-packed binary image.
#[derive(Debug, Default)]
pub struct BitImage {}
/// Thresholder.
#[derive(Debug, Default)]
pub struct Thresholder {}
impl Thresholder {
    /// Binarise.
    pub fn binarize(&mut self, _f: &GrayView<'_>, _c: &DetectorConfig, _out: &mut BitImage) -> u8 {
        0
    }
}
