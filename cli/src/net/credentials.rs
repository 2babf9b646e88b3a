//! `vitastar credentials`: writes the secure deploy's passwords and client configurations
//! ([`vitastar_svc::credentials`]).

use std::path::PathBuf;
use std::process::ExitCode;

use vitastar_svc::credentials;

/// Write the passwords and per-identity Zenoh client configurations of the secure deploy into
/// `<DIR>/credentials/` (identities: the user names of the access-control file). Existing
/// passwords are kept; the client configurations are rewritten for `--endpoint`.
#[derive(clap::Args, Debug)]
pub struct CredentialsArgs {
    /// Directory to write into (`<DIR>/credentials/users.txt` and `<DIR>/credentials/<identity>.json5`).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Router endpoint written into the client configurations (compose: `tcp/router:7447`).
    #[arg(short = 'e', long, default_value = "tcp/router:7447")]
    pub endpoint: String,
    /// The router's access-control file. Default: deploy/zenoh/router-acl.json5 (found via
    /// $VITASTAR_ACL, ./deploy/zenoh, or the source tree).
    #[arg(long, value_name = "FILE")]
    pub acl: Option<PathBuf>,
}

/// `vitastar credentials`.
pub fn run(args: CredentialsArgs) -> anyhow::Result<ExitCode> {
    let acl = credentials::find_acl(args.acl.as_deref())?;
    let c = credentials::write(&args.out, &args.endpoint, &acl)?;
    println!(
        "credentials of {} identities in {} (router dictionary: users.txt; client configs: {})",
        c.identities.len(),
        c.dir.display(),
        c.identities
            .iter()
            .map(|i| format!("{i}.json5"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(ExitCode::SUCCESS)
}
