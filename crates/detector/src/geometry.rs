//! Geometry (stub).
