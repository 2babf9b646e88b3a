//! `.npz` archives: a zip of `.npy` files (what `numpy.savez` writes and `numpy.load` reads).
//!
//! Entries are named `<array>.npy`, written in the order given, with a fixed modification time
//! (1980-01-01 00:00) and permissions 0644 so the bytes depend on the data only.

use std::io::{Read, Seek, Write};
use std::path::Path;

use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, ZipArchive, ZipWriter};

use crate::error::DataError;
use crate::npy::{self, Array};

/// How the entries are stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Compression {
    /// No compression (fastest to read; `numpy.savez`).
    Stored,
    /// Deflate (`numpy.savez_compressed`); the maps compress about 10-50x.
    #[default]
    Deflate,
}

/// Writes named arrays to a zip stream.
pub fn write_to<W: Write + Seek>(
    w: W,
    arrays: &[(&str, Array)],
    compression: Compression,
) -> Result<W, zip::result::ZipError> {
    let mut zw = ZipWriter::new(w);
    for (name, a) in arrays {
        let bytes = npy::encode(a);
        let opts = SimpleFileOptions::default()
            .compression_method(match compression {
                Compression::Stored => CompressionMethod::Stored,
                Compression::Deflate => CompressionMethod::Deflated,
            })
            .compression_level(match compression {
                Compression::Stored => None,
                Compression::Deflate => Some(6),
            })
            .last_modified_time(zip::DateTime::default())
            .unix_permissions(0o644)
            .large_file(bytes.len() as u64 >= u32::MAX as u64);
        zw.start_file(format!("{name}.npy"), opts)?;
        zw.write_all(&bytes)?;
    }
    zw.finish()
}

/// The complete archive bytes.
pub fn encode(arrays: &[(&str, Array)], compression: Compression) -> Result<Vec<u8>, DataError> {
    let cur = write_to(std::io::Cursor::new(Vec::new()), arrays, compression).map_err(|e| {
        DataError::Npz {
            path: "<memory>".into(),
            message: e.to_string(),
        }
    })?;
    Ok(cur.into_inner())
}

/// Writes an archive to a file (through a temporary file renamed into place, so a reader never
/// sees a half-written archive).
pub fn write_file(
    path: &Path,
    arrays: &[(&str, Array)],
    compression: Compression,
) -> Result<u64, DataError> {
    let bytes = encode(arrays, compression)?;
    let werr = |source| DataError::Write {
        path: path.display().to_string(),
        source,
    };
    let tmp = path.with_extension("npz.partial");
    std::fs::write(&tmp, &bytes).map_err(werr)?;
    std::fs::rename(&tmp, path).map_err(werr)?;
    Ok(bytes.len() as u64)
}

/// Reads every `.npy` entry of an archive, in archive order, names without `.npy`.
pub fn read_from<R: Read + Seek>(r: R, label: &str) -> Result<Vec<(String, Array)>, DataError> {
    let zerr = |message: String| DataError::Npz {
        path: label.to_string(),
        message,
    };
    let mut za = ZipArchive::new(r).map_err(|e| zerr(e.to_string()))?;
    let mut out = Vec::new();
    for i in 0..za.len() {
        let mut f = za.by_index(i).map_err(|e| zerr(e.to_string()))?;
        let name = f.name().map_err(|e| zerr(e.to_string()))?.to_string();
        let Some(stem) = name.strip_suffix(".npy") else {
            return Err(zerr(format!("entry {name:?} is not a .npy file")));
        };
        let stem = stem.to_string();
        let mut bytes = Vec::with_capacity(f.size() as usize);
        f.read_to_end(&mut bytes)
            .map_err(|e| zerr(format!("{name}: {e}")))?;
        out.push((stem, npy::decode(&bytes)?));
    }
    Ok(out)
}

/// Reads an archive file.
pub fn read_file(path: &Path) -> Result<Vec<(String, Array)>, DataError> {
    let f = std::fs::File::open(path).map_err(|source| DataError::Read {
        path: path.display().to_string(),
        source,
    })?;
    read_from(std::io::BufReader::new(f), &path.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_both_methods_and_deterministic() {
        let arrays = [
            (
                "maps",
                Array::from_u8(vec![2, 3, 3], (0..18).map(|i| (i % 2) as u8).collect()),
            ),
            ("opt_dist", Array::from_f64(vec![2], &[1.5, 2.0])),
        ];
        for c in [Compression::Stored, Compression::Deflate] {
            let a = encode(&arrays, c).unwrap();
            let b = encode(&arrays, c).unwrap();
            assert_eq!(a, b, "same arrays must give the same bytes");
            let back = read_from(std::io::Cursor::new(a), "mem").unwrap();
            assert_eq!(back.len(), 2);
            assert_eq!(back[0].0, "maps");
            assert_eq!(back[0].1, arrays[0].1);
            assert_eq!(back[1].0, "opt_dist");
            assert_eq!(back[1].1, arrays[1].1);
        }
    }

    #[test]
    fn garbage_is_an_error() {
        let err = read_from(std::io::Cursor::new(b"not a zip".to_vec()), "junk").unwrap_err();
        assert!(matches!(err, DataError::Npz { .. }), "{err}");
    }
}
