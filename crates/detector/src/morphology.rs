//! Opening (stub).
use crate::threshold::BitImage;
/// Open.
pub fn open3x3(_a: &BitImage, _b: &mut BitImage) {}
