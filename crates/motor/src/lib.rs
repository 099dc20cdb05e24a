//! follower-motor (being written).
