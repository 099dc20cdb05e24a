//! # follower-core
//!
//! The vocabulary every other `follower` crate shares, at the bottom of the workspace so that
//! the detector, the scene renderer and the pose can all use it without depending on each
//! other:
//!
//! * [`marker`]: the printed four-circle marker's exact geometry and its circles' roles;
//! * [`image`]: [`GrayView`], a borrowed 8-bit grayscale image, the detector's input;
//! * [`pinhole`]: [`Intrinsics`], the pinhole camera the renderer draws through and the
//!   pose inverts;
//! * [`stats`]: rounding for reports and one sample summary (median, p99) for timings;
//! * [`ramp`]: whether a change of wheel speed brakes or accelerates, for every speed ramp;
//! * [`error`]: [`ImageError`] and [`ConfigIssue`], one problem named by its dotted key, the
//!   type every configuration check in the workspace reports with.
//!
//! No I/O, no allocation beyond error messages, one dependency (`thiserror`).
//!
//! ```
//! use follower_core::{GrayView, Role};
//! let px = [255u8; 16];
//! let view = GrayView::new(&px, 4, 4).unwrap();
//! assert_eq!((view.width(), Role::TL.diameter()), (4, 3.0));
//! ```

#![warn(missing_docs)]

pub mod error;
pub mod image;
pub mod marker;
pub mod pinhole;
pub mod ramp;
pub mod stats;

pub use error::{ConfigIssue, ImageError};
pub use image::GrayView;
pub use marker::Role;
pub use pinhole::Intrinsics;
