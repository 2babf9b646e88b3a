//! The passwords and Zenoh client configurations of the secure deploy (`vitastar credentials`,
//! `vitastar up --secure`).
//!
//! The identities are the user names of the router's access-control file
//! (`deploy/zenoh/router-acl.json5`, the one list of roles): one password each, random, kept
//! across runs. Written under `<DIR>/credentials/`, every file 0600 and the folder 0700:
//!
//! - `users.txt`: the router's dictionary (`transport/auth/usrpwd/dictionary_file`), one
//!   `user:password` a line;
//! - `<identity>.json5`: a complete Zenoh client configuration of that identity (mode client,
//!   the router endpoint, multicast scouting off, the message size limit, its user and password),
//!   ready for `-c FILE` of every service, of `vitastar query`/`vitastar maps` and of Zenoh's own
//!   tools and Python (`zenoh.Config.from_file`).
//!
//! Over mutual TLS the identities are the certificates' common names instead
//! (`deploy/make-certs.sh`).

use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::os::unix::fs::{DirBuilderExt, OpenOptionsExt};
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use vitastar_proto::limits::ZENOH_MAX_MESSAGE_SIZE;

/// What [`write`] produced.
#[derive(Debug)]
pub struct Credentials {
    /// `<DIR>/credentials`.
    pub dir: PathBuf,
    /// The identities, sorted.
    pub identities: Vec<String>,
}

impl Credentials {
    /// The router's dictionary file.
    pub fn users_file(&self) -> PathBuf {
        self.dir.join("users.txt")
    }

    /// The client configuration of `identity`.
    pub fn config_of(&self, identity: &str) -> anyhow::Result<PathBuf> {
        if !self.identities.iter().any(|i| i == identity) {
            bail!(
                "`{identity}` is not an identity of the access-control file (it has: {}); add it there",
                self.identities.join(", ")
            );
        }
        Ok(self.dir.join(format!("{identity}.json5")))
    }
}

/// The access-control file: `explicit`, else `$VITASTAR_ACL`, else `deploy/zenoh/router-acl.json5`
/// in the working directory or the source tree.
pub fn find_acl(explicit: Option<&Path>) -> anyhow::Result<PathBuf> {
    if let Some(p) = explicit {
        return Ok(p.to_path_buf());
    }
    if let Some(p) = std::env::var_os("VITASTAR_ACL") {
        return Ok(PathBuf::from(p));
    }
    let rel = Path::new("deploy/zenoh/router-acl.json5");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .nth(2)
        .map(|r| r.join(rel));
    [Some(rel.to_path_buf()), root]
        .into_iter()
        .flatten()
        .find(|p| p.is_file())
        .context("cannot find deploy/zenoh/router-acl.json5 (pass --acl or set VITASTAR_ACL)")
}

/// The user names of the access-control file's subjects, sorted and unique.
pub fn identities(acl: &Path) -> anyhow::Result<Vec<String>> {
    let cfg = zenoh::Config::from_file(acl)
        .map_err(|e| anyhow::anyhow!("cannot read {}: {e}", acl.display()))?;
    let subjects = cfg
        .get_json("access_control/subjects")
        .map_err(|e| anyhow::anyhow!("{}: no access_control/subjects: {e}", acl.display()))?;
    let subjects: Vec<serde_json::Value> = serde_json::from_str(&subjects)?;
    let mut out: Vec<String> = subjects
        .iter()
        .filter_map(|s| s.get("usernames")?.as_array().cloned())
        .flatten()
        .filter_map(|u| u.as_str().map(str::to_string))
        .collect();
    out.sort();
    out.dedup();
    if out.is_empty() {
        bail!("{} names no user names in its subjects", acl.display());
    }
    for id in &out {
        if id.is_empty()
            || !id
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || b"-_".contains(&b))
        {
            bail!("{}: user name `{id}` is not [A-Za-z0-9_-]+", acl.display());
        }
    }
    Ok(out)
}

/// Writes (or completes) the credentials of `acl`'s identities under `<out>/credentials`.
pub fn write(out: &Path, endpoint: &str, acl: &Path) -> anyhow::Result<Credentials> {
    let identities = identities(acl)?;
    let dir = out.join("credentials");
    std::fs::DirBuilder::new()
        .recursive(true)
        .mode(0o700)
        .create(&dir)
        .with_context(|| format!("cannot create {}", dir.display()))?;
    let users = dir.join("users.txt");
    let mut passwords = match std::fs::read_to_string(&users) {
        Ok(text) => parse_users(&text),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => BTreeMap::new(),
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", users.display())),
    };
    for id in &identities {
        if !passwords.contains_key(id) {
            passwords.insert(id.clone(), random_password()?);
        }
    }
    let dictionary: String = passwords
        .iter()
        .map(|(u, p)| format!("{u}:{p}\n"))
        .collect();
    write_private(&users, dictionary.as_bytes())?;
    for id in &identities {
        let text = client_config(id, &passwords[id], endpoint);
        write_private(&dir.join(format!("{id}.json5")), text.as_bytes())?;
    }
    Ok(Credentials { dir, identities })
}

/// `user:password` lines (blank lines and `#` comments skipped).
fn parse_users(text: &str) -> BTreeMap<String, String> {
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .filter_map(|l| l.split_once(':'))
        .map(|(u, p)| (u.to_string(), p.to_string()))
        .collect()
}

/// 144 random bits from the kernel, as 36 hex digits.
fn random_password() -> anyhow::Result<String> {
    let mut buf = [0u8; 18];
    std::fs::File::open("/dev/urandom")
        .and_then(|mut f| f.read_exact(&mut buf))
        .context("cannot read /dev/urandom")?;
    Ok(buf.iter().map(|b| format!("{b:02x}")).collect())
}

/// The Zenoh client configuration of one identity.
pub fn client_config(identity: &str, password: &str, endpoint: &str) -> String {
    format!(
        r#"// Zenoh client configuration of the identity `{identity}` (written by `vitastar credentials`;
// keep it private: it holds the password).
{{
  mode: "client",
  connect: {{ endpoints: [{endpoint:?}] }},
  scouting: {{ multicast: {{ enabled: false }} }},
  transport: {{
    link: {{ rx: {{ max_message_size: {ZENOH_MAX_MESSAGE_SIZE} }} }},
    auth: {{ usrpwd: {{ user: {identity:?}, password: {password:?} }} }},
  }},
}}
"#
    )
}

/// Writes `bytes` to `path` with mode 0600, through a temporary file and a rename.
fn write_private(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let tmp = path.with_extension("tmp");
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .mode(0o600)
        .open(&tmp)
        .with_context(|| format!("cannot write {}", tmp.display()))?;
    f.write_all(bytes)?;
    f.sync_all()?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    fn acl() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../deploy/zenoh/router-acl.json5")
    }

    #[test]
    fn the_shipped_acl_names_every_role() {
        let ids = identities(&acl()).unwrap();
        for id in [
            "astar-search",
            "go1",
            "guidance-inference",
            "map-ingest",
            "mock",
            "operator",
            "spot",
            "user",
        ] {
            assert!(ids.contains(&id.to_string()), "{id} missing from {ids:?}");
        }
    }

    #[test]
    fn passwords_are_private_random_and_kept_across_runs() {
        let out = std::env::temp_dir().join(format!("vitastar-creds-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let c = write(&out, "tcp/127.0.0.1:7447", &acl()).unwrap();
        let users = std::fs::read_to_string(c.users_file()).unwrap();
        let first = parse_users(&users);
        assert_eq!(
            first.keys().cloned().collect::<Vec<_>>(),
            c.identities,
            "one password per identity"
        );
        let mut distinct: Vec<&String> = first.values().collect();
        distinct.sort();
        distinct.dedup();
        assert_eq!(distinct.len(), first.len(), "passwords repeat");
        assert!(first.values().all(|p| p.len() == 36));
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&c.dir), 0o700);
        assert_eq!(mode(&c.users_file()), 0o600);
        let user = c.config_of("user").unwrap();
        assert_eq!(mode(&user), 0o600);
        // The file is a Zenoh configuration naming the identity and its password.
        let cfg = zenoh::Config::from_file(&user).unwrap();
        assert_eq!(
            cfg.get_json("transport/auth/usrpwd/user").unwrap(),
            "\"user\""
        );
        assert_eq!(
            cfg.get_json("transport/auth/usrpwd/password").unwrap(),
            format!("\"{}\"", first["user"])
        );
        assert_eq!(
            cfg.get_json("connect/endpoints").unwrap(),
            "[\"tcp/127.0.0.1:7447\"]"
        );
        // A second run keeps the passwords and rewrites the endpoint.
        let c2 = write(&out, "tcp/router:7447", &acl()).unwrap();
        let second = parse_users(&std::fs::read_to_string(c2.users_file()).unwrap());
        assert_eq!(first, second);
        let text = std::fs::read_to_string(c2.config_of("user").unwrap()).unwrap();
        assert!(text.contains("tcp/router:7447"), "{text}");
        let err = c2.config_of("intruder").unwrap_err().to_string();
        assert!(err.contains("not an identity"), "{err}");
        std::fs::remove_dir_all(&out).unwrap();
    }
}
