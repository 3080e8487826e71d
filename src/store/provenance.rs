//! Where and when a run ran: the host, the code version, timestamps and content hashes.

use sha2::{Digest, Sha256};

/// Provenance recorded when a run starts.
#[derive(Debug, Clone, PartialEq)]
pub struct Provenance {
    /// The commit the binary was built from (`unknown` outside a git checkout).
    pub git_commit: String,
    /// Whether tracked files had uncommitted changes at build time.
    pub git_dirty: bool,
    /// The crate's version.
    pub crate_version: String,
    /// The machine's host name (`unknown` where none is found).
    pub host: String,
}

impl Provenance {
    /// This binary's provenance (commit captured at build time by build.rs).
    pub fn current() -> Provenance {
        Provenance {
            git_commit: env!("MMICRL_GIT_COMMIT").to_string(),
            git_dirty: env!("MMICRL_GIT_DIRTY") == "1",
            crate_version: env!("CARGO_PKG_VERSION").to_string(),
            host: hostname(),
        }
    }
}

pub(super) fn hostname() -> String {
    std::fs::read_to_string("/etc/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown".into())
}

/// UTC time as RFC 3339 (no dependency for one format).
pub fn now_rfc3339() -> String {
    let d = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    let secs = d.as_secs() as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Howard Hinnant's civil_from_days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + (month <= 2) as i64;
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}.{:03}Z",
        rem / 3600,
        rem / 60 % 60,
        rem % 60,
        d.subsec_millis()
    )
}

/// Lower-case hex SHA-256 of `b`.
pub fn sha256_hex(b: &[u8]) -> String {
    hex::encode(Sha256::digest(b))
}
