//! Scene renderer (being written).
