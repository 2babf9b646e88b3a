//! Errors of the dataset generator. Messages are lower-case, without a trailing period.

/// Everything that can go wrong while generating, writing or reading a dataset.
#[derive(Debug, thiserror::Error)]
pub enum DataError {
    #[error("invalid .npy data: {0}")]
    Npy(String),
    #[error("invalid .npz archive {path}: {message}")]
    Npz { path: String, message: String },
    #[error("cannot write {path}: {source}")]
    Write {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot read {path}: {source}")]
    Read {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("invalid parameter: {0}")]
    BadParameter(String),
    #[error("unknown family `{0}` (known: {known})", known = crate::maps::Family::ALL.iter().map(|f| f.name()).collect::<Vec<_>>().join(", "))]
    UnknownFamily(String),
    #[error(
        "no usable {family} map of shape {shape} after {attempts} attempts (seed stream {seed:#018x}): maps were too blocked or too small for the start bands"
    )]
    Degenerate {
        family: &'static str,
        shape: crate::shape::Shape,
        attempts: u32,
        seed: u64,
    },
    #[error("search failed: {0}")]
    Search(#[from] vitastar_core::PlanError),
    #[error("internal consistency check failed: {0}")]
    Inconsistent(String),
}
