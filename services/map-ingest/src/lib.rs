//! # map-ingest
//!
//! Serves occupancy maps by id over Zenoh.
//!
//! - loads ROS `map_server` YAML maps at start (`--map ID=FILE.yaml`, `--maps-dir DIR`);
//! - answers `vitastar/map/<id>` with the [`MapMsg`] (encoded once per revision, so serving a
//!   map costs no re-encoding) and `vitastar/maps` with the [`MapList`];
//! - accepts new or updated maps on `vitastar/map/<id>/update`, as a put (e.g. from a ROS
//!   adapter's `/map`) or as a get with the map as payload (answered with a [`MapAck`] or an
//!   error); each stored map gets the next revision and is announced with a [`MapChanged`] on
//!   `vitastar/map/<id>/changed`;
//! - holds the liveliness token `vitastar/alive/map-ingest/<zid>`.
//!
//! Invalid payloads (wrong version, malformed, a map whose data does not match its size) are
//! answered with an [`ErrorReply`] (gets) or logged and dropped (puts); they never stop the service.

use std::collections::BTreeMap;
use std::future::Future;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use anyhow::{Context, bail};
use tracing::{info, warn};
use vitastar_proto::{
    ErrorCode, ErrorReply, MapAck, MapChanged, MapList, MapMsg, MapSummary, decode, encode, keys,
};
use vitastar_svc::reply;
use vitastar_svc::zenoh::{Session, bytes::ZBytes};

/// map-ingest: serves ROS YAML occupancy maps by id over Zenoh and accepts updates.
#[derive(clap::Parser, Debug, Clone, Default)]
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
    /// Frame id of the maps' origins.
    #[arg(long = "frame-id", default_value = "map", env = "VITASTAR_FRAME_ID")]
    pub frame_id: String,
}

struct Entry {
    summary: MapSummary,
    /// The encoded [`MapMsg`], shared by every reply.
    bytes: ZBytes,
}

/// The maps being served.
#[derive(Default)]
pub struct Store {
    maps: BTreeMap<String, Entry>,
}

impl Store {
    /// Stores a map under the next revision; returns that revision.
    fn insert(&mut self, mut msg: MapMsg, source: String) -> Result<u64, ErrorReply> {
        keys::validate_id("map id", &msg.id)
            .map_err(|e| ErrorReply::new(ErrorCode::BadRequest, e.to_string()))?;
        msg.to_occupancy().map_err(|e| ErrorReply::from(&e))?;
        let revision = self.maps.get(&msg.id).map_or(1, |e| e.summary.revision + 1);
        msg.revision = revision;
        let bytes = encode(&msg).map_err(ErrorReply::from)?;
        let summary = MapSummary {
            id: msg.id.clone(),
            revision,
            frame_id: msg.frame_id.clone(),
            info: msg.info,
            source,
        };
        self.maps.insert(
            msg.id,
            Entry {
                summary,
                bytes: bytes.into(),
            },
        );
        Ok(revision)
    }

    fn list(&self) -> MapList {
        MapList::new(self.maps.values().map(|e| e.summary.clone()).collect())
    }
}

/// Loads one ROS YAML map as a [`MapMsg`].
pub fn load_map(id: &str, path: &Path, frame_id: &str) -> anyhow::Result<MapMsg> {
    keys::validate_id("map id", id)?;
    let occ = vitastar_core::mapio::load_map_yaml(path).with_context(|| format!("map `{id}`"))?;
    Ok(MapMsg::from_occupancy(id, 0, frame_id, &occ))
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
    for spec in &args.maps {
        let (id, path) = spec
            .split_once('=')
            .with_context(|| format!("--map `{spec}`: expected ID=FILE.yaml"))?;
        add(id.to_string(), PathBuf::from(path))?;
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

/// Loads the maps named by the arguments.
pub fn load_store(args: &Args) -> anyhow::Result<Store> {
    let mut store = Store::default();
    for (id, path) in map_files(args)? {
        let msg = load_map(&id, &path, &args.frame_id)?;
        info!(%id, path = %path.display(), width = msg.info.width, height = msg.info.height, "map loaded");
        store
            .insert(msg, path.display().to_string())
            .map_err(|e| anyhow::anyhow!("map `{id}`: {e}"))?;
    }
    Ok(store)
}

/// Serves `store` on `session` until `shutdown` resolves.
pub async fn serve(
    session: &Session,
    store: Store,
    shutdown: impl Future<Output = ()>,
) -> anyhow::Result<()> {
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
    let _token = vitastar_svc::declare_alive(session, keys::service::MAP_INGEST).await?;
    info!(
        maps = store.lock().unwrap().maps.len(),
        "map-ingest serving"
    );
    tokio::pin!(shutdown);
    loop {
        tokio::select! {
            _ = &mut shutdown => break,
            q = map_q.recv_async() => {
                let Ok(q) = q else { break };
                let id = keys::parse_map_key(q.key_expr().as_str()).ok().map(str::to_string);
                let bytes = id.as_ref().and_then(|id| store.lock().unwrap().maps.get(id).map(|e| e.bytes.clone()));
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
                let result = match reply::payload_of::<MapMsg>(&q) {
                    Err(e) => Err(e),
                    Ok(None) => Err(ErrorReply::new(ErrorCode::BadRequest, "a map update needs the map as payload")),
                    Ok(Some(p)) => accept(session, &store, q.key_expr().as_str(), &p).await,
                };
                reply::result(&q, &result).await;
            }
            s = update_sub.recv_async() => {
                let Ok(s) = s else { break };
                if let Err(e) = vitastar_proto::limits::check_payload_len::<MapMsg>(s.payload().len()) {
                    warn!(key = %s.key_expr(), "map update refused: {}", e.message);
                    continue;
                }
                let bytes = s.payload().to_bytes();
                if let Err(e) = accept(session, &store, s.key_expr().as_str(), &bytes).await {
                    warn!(key = %s.key_expr(), "map update refused: {e}");
                }
            }
        }
    }
    info!("map-ingest stopped");
    Ok(())
}

/// Validates and stores an uploaded map, then announces it.
async fn accept(
    session: &Session,
    store: &Mutex<Store>,
    key: &str,
    payload: &[u8],
) -> Result<MapAck, ErrorReply> {
    let id = keys::parse_map_key(key)
        .map_err(|e| ErrorReply::new(ErrorCode::BadRequest, e.to_string()))?;
    let mut msg: MapMsg = decode(payload)?;
    if !msg.id.is_empty() && msg.id != id {
        return Err(ErrorReply::new(
            ErrorCode::BadRequest,
            format!(
                "map id `{}` in the payload differs from `{id}` in the key",
                msg.id
            ),
        ));
    }
    msg.id = id.to_string();
    let (w, h) = (msg.info.width, msg.info.height);
    let revision = store.lock().unwrap().insert(msg, "put".into())?;
    info!(%id, revision, width = w, height = h, "map stored");
    let key =
        keys::map_changed(id).map_err(|e| ErrorReply::new(ErrorCode::BadRequest, e.to_string()))?;
    reply::publish(session, &key, &MapChanged::new(id, revision)).await;
    Ok(MapAck::new(id, revision))
}
