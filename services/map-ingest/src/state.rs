//! The state directory (`--state-dir`): one file per stored map, each written atomically, and
//! the revision reservation.
//!
//! | file | what |
//! |---|---|
//! | `<id>.map` | one stored map: [`MAGIC`], the SHA3-256 of the body (32 bytes), the body (a msgpack [`StoredMap`]) |
//! | `revision` | decimal text: every revision given so far is below this number (see [`crate::Revisions`]) |
//! | `*.tmp` | a write in progress; never read, removed at start |
//! | `lock` | locked (`flock`) by the map-ingest using the directory; a second one refuses to start |
//!
//! A file is written as `<name>.<pid>.<n>.tmp` in the same directory, flushed to disk
//! (`fsync`), renamed over `<name>` and the directory is flushed too, so after a crash at any
//! moment (`kill -9`, power loss) `<name>` is either the old file or the new one, whole. A file
//! that is cut short or damaged anyway (disk errors, a hand edit) fails its checksum or the
//! validation every upload gets and is skipped with a warning, never served.

use std::collections::BTreeMap;
use std::fs::{self, File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use serde::{Deserialize, Serialize};
use sha3::{Digest, Sha3_256};
use vitastar_proto::{MapInfoMsg, MapLayer, keys};

/// The first 8 bytes of every map file (format 1).
pub const MAGIC: &[u8; 8] = b"VSTMAP\x00\x01";
/// The version of [`StoredMap`] this build writes and reads.
pub const FORMAT: u32 = 1;
/// Suffix of map files.
pub const MAP_SUFFIX: &str = ".map";
/// Suffix of files being written.
pub const TMP_SUFFIX: &str = ".tmp";
/// Name of the revision reservation file.
pub const REVISION_FILE: &str = "revision";
/// Name of the lock file.
pub const LOCK_FILE: &str = "lock";
/// Largest map file read, bytes: the largest map payload and room for the header.
pub const MAX_FILE_BYTES: u64 = (vitastar_proto::limits::MAX_MAP_PAYLOAD_BYTES + (64 << 10)) as u64;

/// Why the state directory could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum StateError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: io::Error,
    },
    #[error("{path}: {why}")]
    Bad { path: String, why: String },
}

fn io_err(path: &Path) -> impl FnOnce(io::Error) -> StateError + '_ {
    move |source| StateError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// One stored map and what map-ingest knows of it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StoredMap {
    /// [`FORMAT`].
    pub format: u32,
    pub id: String,
    pub revision: u64,
    /// Content hash ([`crate::content_hash`]), checked again on loading.
    pub hash: String,
    /// What the map list says as `source`.
    pub source: String,
    /// Loaded from a map file named on the command line (else received over Zenoh).
    pub from_file: bool,
    /// When it was stored, nanoseconds since the Unix epoch.
    pub stored_ns: u64,
    pub frame_id: String,
    pub info: MapInfoMsg,
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
    /// What `data` holds ([`MapLayer`]); absent (occupancy) in files written before costmaps,
    /// which therefore read back as they were.
    #[serde(default, skip_serializing_if = "MapLayer::is_occupancy")]
    pub layer: MapLayer,
}

/// The bytes of a map file: magic, checksum of the body, body.
pub fn encode_file(m: &StoredMap) -> Result<Vec<u8>, StateError> {
    let body = rmp_serde::to_vec_named(m).map_err(|e| StateError::Bad {
        path: m.id.clone(),
        why: format!("cannot encode: {e}"),
    })?;
    let mut out = Vec::with_capacity(MAGIC.len() + 32 + body.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&Sha3_256::digest(&body));
    out.extend_from_slice(&body);
    Ok(out)
}

/// Reads a map file's bytes back; `id` is the id its name says. Any damage is an error.
pub fn decode_file(bytes: &[u8], id: &str) -> Result<StoredMap, String> {
    let head = MAGIC.len() + 32;
    if bytes.len() < head {
        return Err(format!("{} bytes, shorter than the header", bytes.len()));
    }
    if &bytes[..MAGIC.len()] != MAGIC {
        return Err("not a map-ingest map file (bad magic)".into());
    }
    let body = &bytes[head..];
    if Sha3_256::digest(body).as_slice() != &bytes[MAGIC.len()..head] {
        return Err("checksum mismatch (cut short or damaged)".into());
    }
    let m: StoredMap = rmp_serde::from_slice(body).map_err(|e| format!("malformed: {e}"))?;
    if m.format != FORMAT {
        return Err(format!("format {} (this build reads {FORMAT})", m.format));
    }
    if m.id != id {
        return Err(format!(
            "holds map `{}`, its name says `{id}`",
            vitastar_proto::limits::quote(&m.id)
        ));
    }
    Ok(m)
}

/// Writes `bytes` to `path` atomically: temporary file, fsync, rename, fsync of the directory.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), StateError> {
    static N: AtomicU64 = AtomicU64::new(0);
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let n = N.fetch_add(1, Ordering::Relaxed);
    let tmp = dir.join(format!("{name}.{}.{n}{TMP_SUFFIX}", std::process::id()));
    let r = (|| {
        let mut f = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
            .map_err(io_err(&tmp))?;
        f.write_all(bytes).map_err(io_err(&tmp))?;
        f.sync_all().map_err(io_err(&tmp))?;
        drop(f);
        fs::rename(&tmp, path).map_err(io_err(path))?;
        sync_dir(dir)
    })();
    if r.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    r
}

fn sync_dir(dir: &Path) -> Result<(), StateError> {
    File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(io_err(dir))
}

/// What [`StateDir::load_maps`] found.
#[derive(Debug, Default)]
pub struct Loaded {
    /// The readable map files, by id.
    pub maps: BTreeMap<String, StoredMap>,
    /// The files skipped, with the reason (already logged).
    pub skipped: Vec<(PathBuf, String)>,
}

/// An open state directory, locked for this process while any clone of it lives.
#[derive(Clone, Debug)]
pub struct StateDir {
    dir: PathBuf,
    _lock: std::sync::Arc<File>,
}

impl StateDir {
    /// Opens (creates) `dir`, locks it (an error when another process holds it) and removes
    /// the temporary files of interrupted writes; returns how many it removed too.
    pub fn open(dir: &Path) -> Result<(StateDir, usize), StateError> {
        fs::create_dir_all(dir).map_err(io_err(dir))?;
        let lock_path = dir.join(LOCK_FILE);
        let lock = OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lock_path)
            .map_err(io_err(&lock_path))?;
        match lock.try_lock() {
            Ok(()) => {}
            Err(fs::TryLockError::WouldBlock) => {
                return Err(StateError::Bad {
                    path: dir.display().to_string(),
                    why: "another map-ingest uses this state dir".into(),
                });
            }
            Err(fs::TryLockError::Error(e)) => return Err(io_err(&lock_path)(e)),
        }
        let mut removed = 0;
        for e in fs::read_dir(dir).map_err(io_err(dir))? {
            let p = e.map_err(io_err(dir))?.path();
            if p.is_file() && p.to_string_lossy().ends_with(TMP_SUFFIX) {
                fs::remove_file(&p).map_err(io_err(&p))?;
                tracing::warn!(file = %p.display(), "removed an interrupted write");
                removed += 1;
            }
        }
        if removed > 0 {
            sync_dir(dir)?;
        }
        Ok((
            StateDir {
                dir: dir.to_path_buf(),
                _lock: std::sync::Arc::new(lock),
            },
            removed,
        ))
    }

    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// `<dir>/<id>.map`.
    pub fn map_path(&self, id: &str) -> PathBuf {
        self.dir.join(format!("{id}{MAP_SUFFIX}"))
    }

    /// Writes the bytes of a map file ([`encode_file`]) as map `id`, atomically.
    pub fn write_map(&self, id: &str, file: &[u8]) -> Result<(), StateError> {
        write_atomic(&self.map_path(id), file)
    }

    /// Removes map `id` (nothing to do when it has no file), durably.
    pub fn remove_map(&self, id: &str) -> Result<(), StateError> {
        let p = self.map_path(id);
        match fs::remove_file(&p) {
            Ok(()) => sync_dir(&self.dir),
            Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
            Err(e) => Err(io_err(&p)(e)),
        }
    }

    /// Reads every `<id>.map`; a file that cannot be read or is damaged is skipped with a
    /// warning. The maps are checked as files here; [`crate::Store`] validates their content.
    pub fn load_maps(&self) -> Result<Loaded, StateError> {
        let mut out = Loaded::default();
        let mut paths: Vec<PathBuf> = fs::read_dir(&self.dir)
            .map_err(io_err(&self.dir))?
            .filter_map(Result::ok)
            .map(|e| e.path())
            .collect();
        paths.sort();
        for p in paths {
            let Some(name) = p.file_name().and_then(|n| n.to_str()) else {
                continue;
            };
            let Some(id) = name.strip_suffix(MAP_SUFFIX) else {
                continue;
            };
            match read_map_file(&p, id) {
                Ok(m) => {
                    out.maps.insert(m.id.clone(), m);
                }
                Err(why) => {
                    tracing::warn!(file = %p.display(), "stored map skipped, not served: {why}");
                    out.skipped.push((p, why));
                }
            }
        }
        Ok(out)
    }

    /// The revision reservation (`None` when there is none; a damaged one is logged).
    pub fn read_revision(&self) -> Option<u64> {
        let p = self.dir.join(REVISION_FILE);
        let text = match fs::read_to_string(&p) {
            Ok(t) => t,
            Err(e) if e.kind() == io::ErrorKind::NotFound => return None,
            Err(e) => {
                tracing::warn!(file = %p.display(), "revision reservation unreadable, ignored: {e}");
                return None;
            }
        };
        match text.trim().parse() {
            Ok(v) => Some(v),
            Err(e) => {
                tracing::warn!(file = %p.display(), "revision reservation damaged, ignored: {e}");
                None
            }
        }
    }

    /// Writes the revision reservation, atomically.
    pub fn write_revision(&self, end: u64) -> Result<(), StateError> {
        write_atomic(&self.dir.join(REVISION_FILE), format!("{end}\n").as_bytes())
    }
}

fn read_map_file(p: &Path, id: &str) -> Result<StoredMap, String> {
    keys::validate_id("map id", id).map_err(|e| e.to_string())?;
    let len = fs::metadata(p).map_err(|e| e.to_string())?.len();
    if len > MAX_FILE_BYTES {
        return Err(format!("{len} bytes, more than {MAX_FILE_BYTES}"));
    }
    let bytes = fs::read(p).map_err(|e| e.to_string())?;
    decode_file(&bytes, id)
}
