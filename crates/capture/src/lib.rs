//! follower-capture (being written).
