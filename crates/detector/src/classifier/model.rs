//! The classifier's model file: a small binary with a header and a version check.
//!
//! Layout, little-endian: the magic `FLWCIRC\0` (8 bytes); `u32` format version
//! ([`MODEL_VERSION`]); `u32` feature length (must be [`FEATURES`]); `u32` number of SVMs
//! `t`; `u32` number of training vectors `n`; `u32` neighbours `k`; `u32` circle votes
//! needed `v` (1..=k, the operating point `follower train` chose); then `t * (FEATURES + 1)`
//! `f32` SVM weights (each SVM's weights then its bias), `n * t` `f32` training vectors, and
//! `n` label bytes (0: non-circle, 1..: circle-size subclass).

use thiserror::Error;

use super::{FEATURES, MAX_K, MAX_SVMS};

/// The model format version this build reads and writes (2: the circle-vote threshold).
pub const MODEL_VERSION: u32 = 2;
/// Bytes of the header.
const HEADER: usize = 32;
/// The file's first bytes.
pub const MAGIC: &[u8; 8] = b"FLWCIRC\0";

/// A model file that cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ModelError {
    /// Not a classifier model.
    #[error("not a follower classifier model (bad magic bytes)")]
    BadMagic,
    /// Written by another format version.
    #[error("classifier model format version {found}, this build reads version {supported}")]
    Version {
        /// Version in the file.
        found: u32,
        /// Version this build reads.
        supported: u32,
    },
    /// Shorter than its header says.
    #[error("classifier model truncated: need {needed} bytes, got {got}")]
    Truncated {
        /// Bytes the header implies.
        needed: usize,
        /// Bytes present.
        got: usize,
    },
    /// A header field out of range.
    #[error("classifier model: {field} is {value}, expected {expected}")]
    Field {
        /// Header field.
        field: &'static str,
        /// Its value.
        value: u64,
        /// What is accepted.
        expected: &'static str,
    },
    /// A non-finite weight or vector.
    #[error("classifier model holds a non-finite number")]
    NonFinite,
}

/// A trained model: the SVMs and the k-NN training set of their decision vectors.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// Number of SVMs `t` (the length of a decision vector).
    pub svms: usize,
    /// Neighbours voting.
    pub k: usize,
    /// Circle votes among the `k` that make a circle (1..=k): below a majority keeps more
    /// true circles; `follower train` picks it for its validation recall target.
    pub min_votes: usize,
    /// `svms * (FEATURES + 1)` weights: each SVM's weights, then its bias.
    pub weights: Vec<f32>,
    /// `n * svms` decision vectors of the training set.
    pub vectors: Vec<f32>,
    /// `n` labels: 0 non-circle, 1.. circle-size subclass.
    pub labels: Vec<u8>,
}

impl Model {
    /// Checks the sizes and numbers.
    pub fn validate(&self) -> Result<(), ModelError> {
        let field = |field, value: usize, expected| ModelError::Field {
            field,
            value: value as u64,
            expected,
        };
        if !(1..=MAX_SVMS).contains(&self.svms) {
            return Err(field("svms", self.svms, "1..=8"));
        }
        if !(1..=MAX_K).contains(&self.k) {
            return Err(field("k", self.k, "1..=15"));
        }
        if !(1..=self.k).contains(&self.min_votes) {
            return Err(field("min_votes", self.min_votes, "1..=k"));
        }
        if self.weights.len() != self.svms * (FEATURES + 1) {
            return Err(field(
                "weights",
                self.weights.len(),
                "svms * (features + 1)",
            ));
        }
        if self.labels.is_empty() || self.vectors.len() != self.labels.len() * self.svms {
            return Err(field(
                "vectors",
                self.vectors.len(),
                "labels * svms, not empty",
            ));
        }
        if !self
            .weights
            .iter()
            .chain(&self.vectors)
            .all(|v| v.is_finite())
        {
            return Err(ModelError::NonFinite);
        }
        Ok(())
    }

    /// The file's bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(HEADER + 4 * (self.weights.len() + self.vectors.len()));
        out.extend_from_slice(MAGIC);
        for v in [
            MODEL_VERSION,
            FEATURES as u32,
            self.svms as u32,
            self.labels.len() as u32,
            self.k as u32,
            self.min_votes as u32,
        ] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        for v in self.weights.iter().chain(&self.vectors) {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend_from_slice(&self.labels);
        out
    }

    /// Reads a model from its file's bytes.
    pub fn from_bytes(bytes: &[u8]) -> Result<Model, ModelError> {
        if bytes.len() < 8 || &bytes[..8] != MAGIC {
            return Err(ModelError::BadMagic);
        }
        let u32_at = |i: usize| -> Result<u32, ModelError> {
            bytes
                .get(i..i + 4)
                .and_then(|b| b.try_into().ok())
                .map(u32::from_le_bytes)
                .ok_or(ModelError::Truncated {
                    needed: i + 4,
                    got: bytes.len(),
                })
        };
        let version = u32_at(8)?;
        if version != MODEL_VERSION {
            return Err(ModelError::Version {
                found: version,
                supported: MODEL_VERSION,
            });
        }
        let features = u32_at(12)? as usize;
        if features != FEATURES {
            return Err(ModelError::Field {
                field: "features",
                value: features as u64,
                expected: "the feature length of this build",
            });
        }
        let (svms, n, k, min_votes) = (
            u32_at(16)? as usize,
            u32_at(20)? as usize,
            u32_at(24)? as usize,
            u32_at(28)? as usize,
        );
        if !(1..=MAX_SVMS).contains(&svms) {
            return Err(ModelError::Field {
                field: "svms",
                value: svms as u64,
                expected: "1..=8",
            });
        }
        let nw = svms * (FEATURES + 1);
        let nv = n.checked_mul(svms).ok_or(ModelError::Field {
            field: "vectors",
            value: n as u64,
            expected: "a size that fits in memory",
        })?;
        let needed = nw
            .checked_add(nv)
            .and_then(|f| f.checked_mul(4))
            .and_then(|b| b.checked_add(HEADER + n))
            .ok_or(ModelError::Field {
                field: "vectors",
                value: n as u64,
                expected: "a size that fits in memory",
            })?;
        if bytes.len() < needed {
            return Err(ModelError::Truncated {
                needed,
                got: bytes.len(),
            });
        }
        let floats = |start: usize, count: usize| -> Vec<f32> {
            bytes[start..start + 4 * count]
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect()
        };
        let model = Model {
            svms,
            k,
            min_votes,
            weights: floats(HEADER, nw),
            vectors: floats(HEADER + 4 * nw, nv),
            labels: bytes[HEADER + 4 * (nw + nv)..needed].to_vec(),
        };
        model.validate()?;
        Ok(model)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> Model {
        Model {
            svms: 2,
            k: 3,
            min_votes: 2,
            weights: (0..2 * (FEATURES + 1)).map(|i| i as f32 * 0.01).collect(),
            vectors: vec![0.0, 1.0, 2.0, 3.0, -1.0, 0.5],
            labels: vec![0, 1, 2],
        }
    }

    #[test]
    fn round_trips_and_rejects_bad_files_with_typed_errors() {
        let m = model();
        let bytes = m.to_bytes();
        assert_eq!(Model::from_bytes(&bytes).unwrap(), m);
        assert_eq!(Model::from_bytes(b"nonsense"), Err(ModelError::BadMagic));
        let mut v2 = bytes.clone();
        v2[8] = 1;
        assert_eq!(
            Model::from_bytes(&v2),
            Err(ModelError::Version {
                found: 1,
                supported: MODEL_VERSION
            })
        );
        assert!(matches!(
            Model::from_bytes(&bytes[..bytes.len() - 1]),
            Err(ModelError::Truncated { .. })
        ));
        let mut bad_k = bytes.clone();
        bad_k[24] = 0;
        assert!(matches!(
            Model::from_bytes(&bad_k),
            Err(ModelError::Field { field: "k", .. })
        ));
        let mut bad_votes = bytes.clone();
        bad_votes[28] = 4;
        assert!(matches!(
            Model::from_bytes(&bad_votes),
            Err(ModelError::Field {
                field: "min_votes",
                ..
            })
        ));
        let mut nan = bytes;
        nan[HEADER..HEADER + 4].copy_from_slice(&f32::NAN.to_le_bytes());
        assert_eq!(Model::from_bytes(&nan), Err(ModelError::NonFinite));
    }
}
