//! # map-ingest
//!
//! Serves maps by id over Zenoh, and keeps what it is given: occupancy maps, and costmaps
//! (a map whose [`MapMsg::layer`] is `costmap` keeps its `costmap_2d` cost layer, byte for
//! byte, under its revisions and across restarts; astar-search then plans on those costs).
//!
//! - loads ROS `map_server` YAML maps at start (`--map ID=FILE.yaml`, `--maps-dir DIR`);
//! - answers `vitastar/map/<id>` with the [`MapMsg`] (encoded once per revision, so serving a
//!   map costs no re-encoding) and `vitastar/maps` with the [`MapList`];
//! - accepts new or updated maps on `vitastar/map/<id>/update`, as a put (e.g. from a ROS
//!   adapter's `/map`) or as a get with the map as payload (answered with a [`MapAck`] or an
//!   error); each stored map gets a new revision and is announced with a [`MapChanged`] on
//!   `vitastar/map/<id>/changed`;
//! - deletes a map on a get on `vitastar/map/<id>/delete` (an operator's `vitastar maps delete
//!   ID`): answered with a [`MapAck`] with `deleted: true` (or `UNKNOWN_MAP`), announced with a
//!   [`MapChanged`] with `deleted: true` and a revision of its own, so caches drop the map;
//! - holds the liveliness token `vitastar/alive/map-ingest/<zid>`.
//!
//! Invalid payloads (wrong version, malformed, a map whose data does not match its size) are
//! answered with an [`ErrorReply`] (gets) or logged and dropped (puts); they never stop the service.
//!
//! ## Nothing lost: the state directory
//!
//! With `--state-dir DIR` (`VITASTAR_STATE_DIR`) every map map-ingest stores (received over
//! Zenoh or loaded from a file) is written to `DIR/<id>.map` with its metadata (revision,
//! content hash, source) **before** the upload is acknowledged or announced: to a temporary
//! file, flushed with `fsync`, renamed over the old file, and the directory flushed (see
//! [`state`]). A deletion removes the file before it is acknowledged. At start every stored map
//! is loaded back and validated exactly as an upload is (and its content hash recomputed); a
//! damaged, cut-short or foreign file is skipped with a warning and never served, and the
//! temporary files of writes that a crash interrupted are removed. `kill -9` at any moment
//! therefore leaves every map as it was acknowledged last, or as the upload in flight would
//! have stored it (stored but not yet acknowledged), never half of one. One state directory
//! belongs to one map-ingest at a time: it is locked (`DIR/lock`), and a second map-ingest on
//! it refuses to start.
//!
//! Without `--state-dir` maps live in memory only: uploads and deletions are lost when the
//! process ends, and the service says so in a log line at start.
//!
//! **Files and stored maps of the same id.** A map uploaded over Zenoh is the newer word on
//! its id (a robot's live map, an operator's correction), so at start a stored upload is served
//! instead of the file map of the same id (logged); `vitastar maps delete ID` and a restart, or
//! `vitastar maps add` of the file, bring the file's map back. A file map is stored too, so it
//! keeps its revision across restarts while its content stays the same; when the file changed,
//! it gets a new revision (and is announced). A stored file map whose id is no longer named on
//! the command line is dropped at start (announced as deleted). A deleted file map comes back
//! at the next start when its file is still named.
//!
//! ## Revisions
//!
//! Revisions are unique and only grow, across restarts too ([`Revisions`]): a run starts
//! counting at `E * 1000 + 1`, where `E` is its start time in milliseconds since the Unix
//! epoch, raised (with a state directory) above every revision given before, which the file
//! `DIR/revision` reserves in blocks of [`REVISION_BLOCK`]. So the first revision of a fresh
//! start reads as its start time followed by `001`, and a consumer that cached
//! `(id, revision)` never meets other content under that name. Without a state directory this
//! relies on the clock: a run that gives more than 1000 revisions per millisecond of its life,
//! or a clock set back between two runs, could repeat a revision. Every revision also carries
//! the map's content hash (SHA3-256, see `vitastar_proto::map`) in [`MapSummary`],
//! [`MapChanged`] and [`MapAck`]; the same content stored again gets a new revision with the
//! same hash.
//!
//! The revisions given while starting (file maps that are new or changed, dropped file maps)
//! are announced on `vitastar/map/<id>/changed` once the service is up; maps reloaded
//! unchanged keep their revision and are not announced.
//!
//! ## Quota
//!
//! At most `--max-maps N` (`VITASTAR_MAX_MAPS`, default 64) maps are served: an upload of a new
//! id beyond it is refused with `BAD_REQUEST` before its payload is decoded (updates of served
//! ids are always accepted). Map files and stored maps named at start are loaded even beyond
//! it. Every upload's size is checked against the map payload limit
//! (`vitastar_proto::limits::MAX_MAP_PAYLOAD_BYTES`) before it is copied.

pub mod state;

use std::collections::BTreeMap;
use std::future::Future;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use anyhow::{Context, bail};
use sha3::{Digest, Sha3_256};
use tracing::{info, warn};
use vitastar_proto::{
    ErrorCode, ErrorReply, MapAck, MapChanged, MapLayer, MapList, MapMsg, MapSummary,
    PROTOCOL_VERSION, decode, encode, keys,
};
use vitastar_svc::reply;
use vitastar_svc::zenoh::{Session, bytes::ZBytes};

pub use state::{StateDir, StateError, StoredMap};

/// Default of `--max-maps`.
pub const DEFAULT_MAX_MAPS: u32 = 64;

/// Revisions reserved in the state directory at a time.
pub const REVISION_BLOCK: u64 = 1000;

/// map-ingest: serves ROS YAML occupancy maps by id over Zenoh, accepts updates and deletions,
/// and (with --state-dir) keeps every stored map on disk across restarts.
#[derive(clap::Parser, Debug, Clone)]
#[command(name = "map-ingest", version, about)]
pub struct Args {
    #[command(flatten)]
    pub zenoh: vitastar_svc::ZenohArgs,
    /// A map to serve, as ID=PATH to a ROS map_server YAML file. Repeatable.
    #[arg(
        long = "map",
        value_name = "ID=FILE.yaml",
        env = "VITASTAR_MAPS",
        value_delimiter = ','
    )]
    pub maps: Vec<String>,
    /// Serve every `<DIR>/<id>/map.yaml` and every `<DIR>/<id>.yaml` under that id.
    #[arg(long = "maps-dir", value_name = "DIR", env = "VITASTAR_MAPS_DIR")]
    pub maps_dir: Option<PathBuf>,
    /// A costmap to serve, as ID=PATH to a ROS map_server YAML file in `mode: raw` whose pixels
    /// are costmap_2d costs (0..=252 traversable, 253 inscribed, 254 lethal, 255 unknown): kept
    /// as they are, and planned on with the costmap model. Repeatable.
    #[arg(
        long = "costmap",
        value_name = "ID=FILE.yaml",
        env = "VITASTAR_COSTMAPS",
        value_delimiter = ','
    )]
    pub costmaps: Vec<String>,
    /// Frame id of the maps' origins.
    #[arg(long = "frame-id", default_value = "map", env = "VITASTAR_FRAME_ID")]
    pub frame_id: String,
    /// Directory (created if missing) where every stored map and its revision are written,
    /// durably, before an upload is acknowledged; reloaded at start. One map-ingest per
    /// directory. Default: none, maps received over Zenoh are kept in memory only and lost
    /// at exit.
    #[arg(long = "state-dir", value_name = "DIR", env = "VITASTAR_STATE_DIR")]
    pub state_dir: Option<PathBuf>,
    /// Most map ids served at once, file maps included; an upload of a new id beyond it is
    /// refused with BAD_REQUEST (updates of served ids are not). Map files and stored maps
    /// load at start even beyond it.
    #[arg(
        long = "max-maps",
        value_name = "N",
        env = "VITASTAR_MAX_MAPS",
        default_value_t = DEFAULT_MAX_MAPS,
        value_parser = clap::value_parser!(u32).range(1..)
    )]
    pub max_maps: u32,
}

impl Default for Args {
    fn default() -> Self {
        Self {
            zenoh: Default::default(),
            maps: vec![],
            costmaps: vec![],
            maps_dir: None,
            frame_id: "map".into(),
            state_dir: None,
            max_maps: DEFAULT_MAX_MAPS,
        }
    }
}

/// The content hash of a map: lower-case hex SHA3-256 of its frame, info and cells, laid out
/// as `vitastar_proto::map` documents (id and revision are not part of it).
pub fn content_hash(msg: &MapMsg) -> String {
    let mut h = Sha3_256::new();
    h.update((msg.frame_id.len() as u64).to_le_bytes());
    h.update(msg.frame_id.as_bytes());
    h.update(msg.info.width.to_le_bytes());
    h.update(msg.info.height.to_le_bytes());
    for v in [
        msg.info.resolution,
        msg.info.origin.x,
        msg.info.origin.y,
        msg.info.origin.yaw,
    ] {
        h.update(v.to_le_bytes());
    }
    h.update(&msg.data);
    if msg.layer == MapLayer::Costmap {
        h.update(b"costmap");
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// Milliseconds since the Unix epoch, now.
fn now_ms() -> u64 {
    vitastar_proto::now_ns() / 1_000_000
}

/// The revisions map-ingest gives: unique, growing, across restarts (see the crate docs).
#[derive(Debug)]
pub struct Revisions {
    next: u64,
    /// Every revision below it is reserved (written to the state directory, when there is one).
    reserved: u64,
    state: Option<StateDir>,
}

impl Revisions {
    /// Starts counting at `now_ms * 1000 + 1`, or at `floor` (every revision given before is
    /// below it) when that is higher.
    pub fn start(now_ms: u64, floor: u64, state: Option<StateDir>) -> Self {
        let next = now_ms.saturating_mul(1000).saturating_add(1).max(floor);
        Self {
            next,
            reserved: next,
            state,
        }
    }

    /// The next revision. With a state directory a new block is reserved on disk first.
    pub fn give(&mut self) -> Result<u64, StateError> {
        if self.next >= self.reserved {
            let end = self.next.saturating_add(REVISION_BLOCK);
            if let Some(s) = &self.state {
                s.write_revision(end)?;
            }
            self.reserved = end;
        }
        let r = self.next;
        self.next += 1;
        Ok(r)
    }
}

struct Entry {
    summary: MapSummary,
    /// The encoded [`MapMsg`], shared by every reply.
    bytes: ZBytes,
}

/// A validated map with its revision, not yet on disk nor served ([`Store::prepare`]).
pub struct Prepared {
    id: String,
    entry: Entry,
    /// The state file's bytes, when there is a state directory.
    file: Option<Vec<u8>>,
}

impl Prepared {
    /// Writes the map to the state directory (blocking; nothing to do without one).
    pub fn persist(&self, state: Option<&StateDir>) -> Result<(), StateError> {
        match (state, &self.file) {
            (Some(s), Some(f)) => s.write_map(&self.id, f),
            _ => Ok(()),
        }
    }

    pub fn revision(&self) -> u64 {
        self.entry.summary.revision
    }
}

fn bad(msg: impl Into<String>) -> ErrorReply {
    ErrorReply::new(ErrorCode::BadRequest, msg)
}

fn not_stored(e: &StateError) -> ErrorReply {
    ErrorReply::new(ErrorCode::Unknown, format!("map not stored: {e}"))
}

/// Checks a map the way every upload is checked: its id, then its size, resolution, origin,
/// cell count and values.
pub fn validate(msg: &MapMsg) -> Result<(), ErrorReply> {
    keys::validate_id("map id", &msg.id).map_err(|e| bad(e.to_string()))?;
    msg.validate_cells().map_err(|e| ErrorReply::from(&e))?;
    Ok(())
}

/// The maps being served, their revisions and (optionally) their state directory.
pub struct Store {
    maps: BTreeMap<String, Entry>,
    revisions: Revisions,
    state: Option<StateDir>,
    max_maps: usize,
    /// Revisions given while loading, announced once serving.
    announce: Vec<MapChanged>,
}

impl Default for Store {
    fn default() -> Self {
        Store::new(Revisions::start(now_ms(), 0, None), None, DEFAULT_MAX_MAPS)
    }
}

impl Store {
    pub fn new(revisions: Revisions, state: Option<StateDir>, max_maps: u32) -> Self {
        Store {
            maps: BTreeMap::new(),
            revisions,
            state,
            max_maps: max_maps as usize,
            announce: vec![],
        }
    }

    /// The state directory, if any.
    pub fn state(&self) -> Option<&StateDir> {
        self.state.as_ref()
    }

    /// Refuses an upload of a new id when the store is full (before its payload is decoded).
    pub fn check_quota(&self, id: &str) -> Result<(), ErrorReply> {
        if self.maps.len() >= self.max_maps && !self.maps.contains_key(id) {
            return Err(bad(format!(
                "map `{id}` refused: map-ingest serves {} maps, its quota (--max-maps {}); delete one first",
                self.maps.len(),
                self.max_maps
            )));
        }
        Ok(())
    }

    /// Validates a map and gives it the next revision; the caller then persists it
    /// ([`Prepared::persist`]) and serves it ([`Store::commit`]).
    pub fn prepare(
        &mut self,
        mut msg: MapMsg,
        source: String,
        from_file: bool,
    ) -> Result<Prepared, ErrorReply> {
        validate(&msg)?;
        if !from_file {
            self.check_quota(&msg.id)?;
        }
        let hash = content_hash(&msg);
        msg.revision = self.revisions.give().map_err(|e| not_stored(&e))?;
        msg.version = PROTOCOL_VERSION;
        let bytes = encode(&msg).map_err(ErrorReply::from)?;
        let summary = MapSummary {
            id: msg.id.clone(),
            revision: msg.revision,
            frame_id: msg.frame_id.clone(),
            info: msg.info,
            source: source.clone(),
            hash: hash.clone(),
            layer: msg.layer,
        };
        let file = match &self.state {
            None => None,
            Some(_) => Some(
                state::encode_file(&StoredMap {
                    format: state::FORMAT,
                    id: msg.id.clone(),
                    revision: msg.revision,
                    hash,
                    source,
                    from_file,
                    stored_ns: vitastar_proto::now_ns(),
                    frame_id: msg.frame_id,
                    info: msg.info,
                    data: msg.data,
                    layer: msg.layer,
                })
                .map_err(|e| not_stored(&e))?,
            ),
        };
        Ok(Prepared {
            id: msg.id,
            entry: Entry {
                summary,
                bytes: bytes.into(),
            },
            file,
        })
    }

    /// Serves a prepared (and persisted) map; its ack.
    pub fn commit(&mut self, p: Prepared) -> MapAck {
        let s = &p.entry.summary;
        let ack = MapAck::new(&s.id, s.revision).with_hash(&s.hash);
        self.maps.insert(p.id, p.entry);
        ack
    }

    /// [`Store::prepare`], persist, [`Store::commit`], in one blocking call.
    pub fn insert(
        &mut self,
        msg: MapMsg,
        source: String,
        from_file: bool,
    ) -> Result<MapAck, ErrorReply> {
        let p = self.prepare(msg, source, from_file)?;
        p.persist(self.state.as_ref()).map_err(|e| not_stored(&e))?;
        Ok(self.commit(p))
    }

    /// Serves a map loaded from the state directory under its stored revision, after the
    /// checks of an upload and of its content hash.
    pub fn restore(&mut self, m: StoredMap) -> Result<(), String> {
        let msg = MapMsg {
            version: PROTOCOL_VERSION,
            id: m.id,
            revision: m.revision,
            frame_id: m.frame_id,
            info: m.info,
            data: m.data,
            layer: m.layer,
        };
        validate(&msg).map_err(|e| e.to_string())?;
        let hash = content_hash(&msg);
        if hash != m.hash {
            return Err(format!(
                "content hash {hash} differs from the stored {}",
                vitastar_proto::limits::quote(&m.hash)
            ));
        }
        let bytes = encode(&msg).map_err(|e| e.to_string())?;
        let summary = MapSummary {
            id: msg.id.clone(),
            revision: msg.revision,
            frame_id: msg.frame_id,
            info: msg.info,
            source: m.source,
            hash,
            layer: msg.layer,
        };
        self.maps.insert(
            msg.id,
            Entry {
                summary,
                bytes: bytes.into(),
            },
        );
        Ok(())
    }

    /// Gives the deletion of map `id` its revision (`UNKNOWN_MAP` when it is not served); the
    /// caller removes its file ([`Store::persist_delete`]) and then [`Store::commit_delete`]s.
    pub fn prepare_delete(&mut self, id: &str) -> Result<u64, ErrorReply> {
        if !self.maps.contains_key(id) {
            return Err(ErrorReply::new(
                ErrorCode::UnknownMap,
                format!("no map `{id}` is served"),
            ));
        }
        self.revisions.give().map_err(|e| not_stored(&e))
    }

    /// Removes map `id`'s state file (blocking; nothing to do without a state directory).
    pub fn persist_delete(state: Option<&StateDir>, id: &str) -> Result<(), StateError> {
        state.map_or(Ok(()), |s| s.remove_map(id))
    }

    /// Stops serving map `id`; the ack of its deletion as `revision`.
    pub fn commit_delete(&mut self, id: &str, revision: u64) -> MapAck {
        self.maps.remove(id);
        MapAck::deleted(id, revision)
    }

    /// Deletes map `id` in one blocking call.
    pub fn delete(&mut self, id: &str) -> Result<MapAck, ErrorReply> {
        let revision = self.prepare_delete(id)?;
        Self::persist_delete(self.state.as_ref(), id).map_err(|e| not_stored(&e))?;
        Ok(self.commit_delete(id, revision))
    }

    /// The summary of map `id`, if served.
    pub fn summary(&self, id: &str) -> Option<&MapSummary> {
        self.maps.get(id).map(|e| &e.summary)
    }

    /// The encoded map `id`, if served.
    pub fn bytes(&self, id: &str) -> Option<ZBytes> {
        self.maps.get(id).map(|e| e.bytes.clone())
    }

    /// How many maps are served.
    pub fn len(&self) -> usize {
        self.maps.len()
    }

    pub fn is_empty(&self) -> bool {
        self.maps.is_empty()
    }

    pub fn list(&self) -> MapList {
        MapList::new(self.maps.values().map(|e| e.summary.clone()).collect())
    }

    /// The announcements of the revisions given while loading (taken once).
    pub fn take_announcements(&mut self) -> Vec<MapChanged> {
        std::mem::take(&mut self.announce)
    }
}

/// Loads one ROS YAML map as a [`MapMsg`]: an occupancy map, or with `layer` costmap a
/// `raw`-mode costmap image (`vitastar_core::costmap::Costmap::load_raw_map_yaml`).
pub fn load_map(id: &str, path: &Path, frame_id: &str, layer: MapLayer) -> anyhow::Result<MapMsg> {
    keys::validate_id("map id", id)?;
    if layer == MapLayer::Costmap {
        let c = vitastar_core::costmap::Costmap::load_raw_map_yaml(path)
            .with_context(|| format!("costmap `{id}`"))?;
        return Ok(MapMsg::from_costmap(id, 0, frame_id, &c));
    }
    let occ = vitastar_core::mapio::load_map_yaml(path).with_context(|| format!("map `{id}`"))?;
    Ok(MapMsg::from_occupancy(id, 0, frame_id, &occ))
}

/// The layer of the file map `id`: costmap when `--costmap` named it.
fn file_layer(args: &Args, id: &str) -> MapLayer {
    let named = args
        .costmaps
        .iter()
        .any(|spec| spec.split_once('=').is_some_and(|(i, _)| i == id));
    if named {
        MapLayer::Costmap
    } else {
        MapLayer::Occupancy
    }
}

/// The (id, path) pairs named by the arguments, sorted by id; duplicates are an error.
pub fn map_files(args: &Args) -> anyhow::Result<Vec<(String, PathBuf)>> {
    let mut out: BTreeMap<String, PathBuf> = BTreeMap::new();
    let mut add = |id: String, path: PathBuf| -> anyhow::Result<()> {
        if let Some(prev) = out.insert(id.clone(), path.clone()) {
            bail!(
                "map id `{id}` given twice ({} and {})",
                prev.display(),
                path.display()
            );
        }
        Ok(())
    };
    if let Some(dir) = &args.maps_dir {
        let rd = std::fs::read_dir(dir)
            .with_context(|| format!("cannot read maps dir {}", dir.display()))?;
        let mut entries: Vec<_> = rd.filter_map(Result::ok).map(|e| e.path()).collect();
        entries.sort();
        for p in entries {
            let name = p
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("")
                .to_string();
            if p.is_dir() && p.join("map.yaml").is_file() {
                add(name, p.join("map.yaml"))?;
            } else if p.extension().is_some_and(|e| e == "yaml" || e == "yml") {
                add(name, p)?;
            }
        }
    }
    for (flag, specs) in [("--map", &args.maps), ("--costmap", &args.costmaps)] {
        for spec in specs {
            let (id, path) = spec
                .split_once('=')
                .with_context(|| format!("{flag} `{spec}`: expected ID=FILE.yaml"))?;
            add(id.to_string(), PathBuf::from(path))?;
        }
    }
    Ok(out.into_iter().collect())
}

/// Runs the service until SIGINT/SIGTERM.
pub async fn run(args: Args) -> anyhow::Result<()> {
    let store = load_store(&args)?;
    let Some(session) = args.zenoh.open(vitastar_svc::shutdown_signal()).await? else {
        return Ok(());
    };
    let r = serve(&session, store, vitastar_svc::shutdown_signal()).await;
    vitastar_svc::close(session).await;
    r
}

/// Loads the state directory (if any) and the maps named by the arguments, as the crate docs
/// say; fails on a map file that cannot be loaded or a state directory that cannot be opened.
pub fn load_store(args: &Args) -> anyhow::Result<Store> {
    load_store_at(args, now_ms())
}

/// [`load_store`] with the clock reading `now_ms` (milliseconds since the Unix epoch).
pub fn load_store_at(args: &Args, now_ms: u64) -> anyhow::Result<Store> {
    let (state, loaded, floor) = match &args.state_dir {
        None => {
            info!(
                "no --state-dir: maps received over Zenoh are kept in memory only and are lost when map-ingest stops"
            );
            (None, state::Loaded::default(), 0)
        }
        Some(dir) => {
            let (state, removed) = StateDir::open(dir)
                .with_context(|| format!("cannot open the state dir {}", dir.display()))?;
            let loaded = state.load_maps()?;
            let floor = loaded
                .maps
                .values()
                .map(|m| m.revision.saturating_add(1))
                .chain(state.read_revision())
                .max()
                .unwrap_or(0);
            info!(
                dir = %dir.display(),
                stored = loaded.maps.len(),
                skipped = loaded.skipped.len(),
                interrupted_writes_removed = removed,
                "state dir: every stored map is written here before it is acknowledged"
            );
            (Some(state), loaded, floor)
        }
    };
    let revisions = Revisions::start(now_ms, floor, state.clone());
    let mut store = Store::new(revisions, state, args.max_maps);
    let mut stored = loaded.maps;
    for (id, path) in map_files(args)? {
        let msg = load_map(&id, &path, &args.frame_id, file_layer(args, &id))?;
        let source = path.display().to_string();
        let hash = content_hash(&msg);
        if let Some(m) = stored.remove(&id) {
            let (revision, same) = (
                m.revision,
                m.from_file && m.source == source && m.hash == hash,
            );
            if !m.from_file || same {
                match store.restore(m) {
                    Ok(()) if same => {
                        info!(%id, revision, path = %path.display(), "map loaded, unchanged since it was stored");
                        continue;
                    }
                    Ok(()) => {
                        info!(%id, revision, file = %path.display(), "the map uploaded over Zenoh is served instead of the file map (delete it to serve the file)");
                        continue;
                    }
                    Err(why) => warn!(%id, "stored map skipped, not served: {why}"),
                }
            }
        }
        let ack = store
            .insert(msg, source, true)
            .map_err(|e| anyhow::anyhow!("map `{id}`: {e}"))?;
        let s = store.summary(&id).context("map just stored")?;
        info!(%id, revision = ack.revision, path = %path.display(), width = s.info.width, height = s.info.height, "map loaded");
        store
            .announce
            .push(MapChanged::new(&id, ack.revision).with_hash(ack.hash));
    }
    for (id, m) in stored {
        if m.from_file {
            let ack = store_drop(&mut store, &id)?;
            info!(%id, revision = ack.revision, file = %m.source, "stored file map dropped: its file is no longer named");
            store.announce.push(MapChanged::deleted(&id, ack.revision));
            continue;
        }
        let revision = m.revision;
        match store.restore(m) {
            Ok(()) => info!(%id, revision, "stored map loaded"),
            Err(why) => warn!(%id, "stored map skipped, not served: {why}"),
        }
    }
    Ok(store)
}

/// Removes the state file of a stored map that is not served, under a new revision.
fn store_drop(store: &mut Store, id: &str) -> anyhow::Result<MapAck> {
    let revision = store.revisions.give()?;
    Store::persist_delete(store.state.as_ref(), id)?;
    Ok(MapAck::deleted(id, revision))
}

/// Serves `store` on `session` until `shutdown` resolves.
pub async fn serve(
    session: &Session,
    mut store: Store,
    shutdown: impl Future<Output = ()>,
) -> anyhow::Result<()> {
    let announce = store.take_announcements();
    let store = Arc::new(Mutex::new(store));
    let zerr = vitastar_svc::zerr;
    let map_q = session
        .declare_queryable(keys::MAP_ANY)
        .await
        .map_err(zerr)?;
    let list_q = session.declare_queryable(keys::MAPS).await.map_err(zerr)?;
    let update_q = session
        .declare_queryable(keys::MAP_UPDATE_ANY)
        .await
        .map_err(zerr)?;
    let update_sub = session
        .declare_subscriber(keys::MAP_UPDATE_ANY)
        .await
        .map_err(zerr)?;
    let delete_q = session
        .declare_queryable(keys::MAP_DELETE_ANY)
        .await
        .map_err(zerr)?;
    let _token = vitastar_svc::declare_alive(session, keys::service::MAP_INGEST).await?;
    for c in &announce {
        if let Ok(key) = keys::map_changed(&c.id) {
            reply::publish(session, &key, c).await;
        }
    }
    info!(
        maps = store.lock().unwrap().len(),
        announced = announce.len(),
        "map-ingest serving"
    );
    tokio::pin!(shutdown);
    loop {
        tokio::select! {
            _ = &mut shutdown => break,
            q = map_q.recv_async() => {
                let Ok(q) = q else { break };
                let id = keys::parse_map_key(q.key_expr().as_str()).ok().map(str::to_string);
                let bytes = id.as_ref().and_then(|id| store.lock().unwrap().bytes(id));
                match (id, bytes) {
                    (_, Some(bytes)) => {
                        if let Err(e) = q.reply(q.key_expr().clone(), bytes).encoding(reply::msgpack()).await {
                            warn!("cannot reply: {e}");
                        }
                    }
                    (id, None) => {
                        let id = id.unwrap_or_else(|| q.key_expr().to_string());
                        reply::error(&q, &ErrorReply::new(ErrorCode::UnknownMap, format!("no map `{id}` is served"))).await;
                    }
                }
            }
            q = list_q.recv_async() => {
                let Ok(q) = q else { break };
                let list = store.lock().unwrap().list();
                reply::ok(&q, &list).await;
            }
            q = update_q.recv_async() => {
                let Ok(q) = q else { break };
                let key = q.key_expr().as_str();
                let result = match check_upload(&store, key).and_then(|_| reply::payload_of::<MapMsg>(&q)) {
                    Err(e) => Err(e),
                    Ok(None) => Err(bad("a map update needs the map as payload")),
                    Ok(Some(p)) => accept(session, &store, key, &p).await,
                };
                if let Err(e) = &result {
                    warn!(%key, "map upload refused: {e}");
                }
                reply::result(&q, &result).await;
            }
            s = update_sub.recv_async() => {
                let Ok(s) = s else { break };
                let key = s.key_expr().as_str();
                let checked = check_upload(&store, key).and_then(|_| {
                    vitastar_proto::limits::check_payload_len::<MapMsg>(s.payload().len())
                });
                if let Err(e) = checked {
                    warn!(%key, "map update refused: {}", e.message);
                    continue;
                }
                let bytes = s.payload().to_bytes();
                if let Err(e) = accept(session, &store, key, &bytes).await {
                    warn!(%key, "map update refused: {e}");
                }
            }
            q = delete_q.recv_async() => {
                let Ok(q) = q else { break };
                let result = delete(session, &store, q.key_expr().as_str()).await;
                reply::result(&q, &result).await;
            }
        }
    }
    info!("map-ingest stopped");
    Ok(())
}

/// The id of a map key, as a `BAD_REQUEST` when it is not one.
fn key_id(key: &str) -> Result<&str, ErrorReply> {
    keys::parse_map_key(key).map_err(|e| bad(e.to_string()))
}

/// The checks of an upload before its payload is copied: its key, the quota.
fn check_upload(store: &Mutex<Store>, key: &str) -> Result<(), ErrorReply> {
    let id = key_id(key)?;
    store.lock().unwrap().check_quota(id)
}

/// Validates and stores an uploaded map (on disk first, with a state directory), then
/// announces it.
async fn accept(
    session: &Session,
    store: &Arc<Mutex<Store>>,
    key: &str,
    payload: &[u8],
) -> Result<MapAck, ErrorReply> {
    let id = key_id(key)?;
    let mut msg: MapMsg = decode(payload)?;
    if !msg.id.is_empty() && msg.id != id {
        return Err(bad(format!(
            "map id `{}` in the payload differs from `{id}` in the key",
            vitastar_proto::limits::quote(&msg.id)
        )));
    }
    msg.id = id.to_string();
    let (w, h) = (msg.info.width, msg.info.height);
    let (prepared, state) = {
        let mut st = store.lock().unwrap();
        (st.prepare(msg, "put".into(), false)?, st.state.clone())
    };
    let prepared =
        tokio::task::spawn_blocking(move || prepared.persist(state.as_ref()).map(|()| prepared))
            .await
            .map_err(|e| ErrorReply::new(ErrorCode::Unknown, format!("store task failed: {e}")))?
            .map_err(|e| {
                warn!(%id, "map not stored: {e}");
                not_stored(&e)
            })?;
    let ack = store.lock().unwrap().commit(prepared);
    info!(%id, revision = ack.revision, hash = %ack.hash, width = w, height = h, "map stored");
    let key = keys::map_changed(id).map_err(|e| bad(e.to_string()))?;
    reply::publish(
        session,
        &key,
        &MapChanged::new(id, ack.revision).with_hash(&ack.hash),
    )
    .await;
    Ok(ack)
}

/// Deletes a map (its file first, with a state directory), then announces the deletion.
async fn delete(
    session: &Session,
    store: &Arc<Mutex<Store>>,
    key: &str,
) -> Result<MapAck, ErrorReply> {
    let id = key_id(key)?.to_string();
    let (revision, state) = {
        let mut st = store.lock().unwrap();
        (st.prepare_delete(&id)?, st.state.clone())
    };
    let file_id = id.clone();
    tokio::task::spawn_blocking(move || Store::persist_delete(state.as_ref(), &file_id))
        .await
        .map_err(|e| ErrorReply::new(ErrorCode::Unknown, format!("delete task failed: {e}")))?
        .map_err(|e| ErrorReply::new(ErrorCode::Unknown, format!("map not deleted: {e}")))?;
    let ack = store.lock().unwrap().commit_delete(&id, revision);
    info!(%id, revision, "map deleted");
    let key = keys::map_changed(&id).map_err(|e| bad(e.to_string()))?;
    reply::publish(session, &key, &MapChanged::deleted(&id, revision)).await;
    Ok(ack)
}

#[cfg(test)]
mod tests;
