//! Claims: how several workers share one results directory without training
//! a run twice.
//!
//! Before training run `k` of an agent a worker creates
//! `runs/<agent>/run-<k>.claim` with `O_EXCL` (`create_new`), so of two
//! workers only one succeeds; the file holds the worker's host, pid and start
//! time, and is removed once the run's CSV has landed. A claim whose worker is
//! gone is taken over: on the same host when its pid no longer runs, on any
//! host when it is older than the stale limit (`--stale-after`, 48 hours by
//! default: a longer run on another host must be given a longer limit).
//!
//! Taking over is itself exclusive: the taker first creates
//! `run-<k>.claim.takeover-<h>` with `O_EXCL`, `h` a hash of the stale claim's
//! text, and only the worker that created it removes the stale claim and
//! claims the run. Takeover files stay until the run's CSV lands, so a slow
//! worker that judged the same claim stale cannot remove the new one.
//!
//! This needs a filesystem where `O_EXCL` and `rename` are atomic: local
//! disks, NFSv3 and later, Lustre, GPFS, BeeGFS.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// What a claim file holds.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Claim {
    /// The worker's host name.
    pub host: String,
    /// The worker's process id.
    pub pid: u32,
    /// When the claim was made, in seconds since the Unix epoch.
    pub start: u64,
}

impl Claim {
    /// A claim by this process, now.
    pub fn mine() -> Claim {
        Claim { host: host_name(), pid: std::process::id(), start: now() }
    }

    /// Whether the claim's worker is gone: its host is this one and its pid
    /// does not run, or the claim is older than `stale_after`.
    pub fn is_stale(&self, stale_after: Duration) -> bool {
        if now().saturating_sub(self.start) > stale_after.as_secs() {
            return true;
        }
        self.host == host_name() && !process_runs(self.pid)
    }
}

/// What [`try_claim`] found.
#[derive(Debug, PartialEq)]
pub enum Outcome {
    /// This worker holds the claim and must train the run, then [`release`].
    Claimed,
    /// Another live worker holds it.
    Taken(Claim),
}

fn now() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0)
}

/// The host name, as the kernel has it (`/proc/sys/kernel/hostname`, else
/// `$HOSTNAME`).
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .ok()
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown".into())
}

/// Whether process `pid` runs on this host (Linux: `/proc/<pid>` exists; a
/// zombie counts as gone). Elsewhere, assume it does: only the age limit
/// then takes a claim over.
fn process_runs(pid: u32) -> bool {
    if !Path::new("/proc/self").exists() {
        return true;
    }
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        // The state follows the command name in parentheses.
        Ok(stat) => stat.rsplit_once(')').and_then(|(_, rest)| rest.split_whitespace().next()) != Some("Z"),
        Err(_) => false,
    }
}

fn takeover_path(claim: &Path, text: &str) -> PathBuf {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    let name = claim.file_name().and_then(|n| n.to_str()).unwrap_or("claim");
    claim.with_file_name(format!("{name}.takeover-{h:016x}"))
}

fn create_exclusive(path: &Path, text: &str) -> std::io::Result<bool> {
    match std::fs::OpenOptions::new().write(true).create_new(true).open(path) {
        Ok(mut f) => {
            f.write_all(text.as_bytes())?;
            f.sync_all()?;
            Ok(true)
        }
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(false),
        Err(e) => Err(e),
    }
}

/// Claims the run whose claim file is `path`, taking over a stale claim.
pub fn try_claim(path: &Path, stale_after: Duration) -> std::io::Result<Outcome> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let mine = serde_json::to_string(&Claim::mine()).expect("serialisable");
    // A few rounds: a claim may vanish (its run finished) between our
    // attempt and our reading it.
    for _ in 0..4 {
        if create_exclusive(path, &mine)? {
            return Ok(Outcome::Claimed);
        }
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
            Err(e) => return Err(e),
        };
        // A claim being written (created, not yet filled) is stale only
        // after a minute: its worker died between creating and writing it.
        let (theirs, stale) = match serde_json::from_str::<Claim>(&text) {
            Ok(c) => {
                let stale = c.is_stale(stale_after);
                (c, stale)
            }
            Err(_) => {
                let age = std::fs::metadata(path).and_then(|m| m.modified()).ok().and_then(|t| t.elapsed().ok());
                (Claim { host: "?".into(), pid: 0, start: now() }, age.is_some_and(|a| a.as_secs() > 60))
            }
        };
        if !stale {
            return Ok(Outcome::Taken(theirs));
        }
        if !create_exclusive(&takeover_path(path, &text), &mine)? {
            // Another worker is taking it over.
            return Ok(Outcome::Taken(theirs));
        }
        // Ours alone: only the takeover's creator removes this claim.
        if std::fs::read_to_string(path).ok().as_deref() == Some(text.as_str()) {
            std::fs::remove_file(path)?;
        }
    }
    Ok(Outcome::Taken(Claim { host: "?".into(), pid: 0, start: now() }))
}

/// Removes the claim at `path` and its takeover files, once the run's CSV
/// (or failure record) has landed.
pub fn release(path: &Path) {
    let _ = std::fs::remove_file(path);
    let (Some(dir), Some(name)) = (path.parent(), path.file_name().and_then(|n| n.to_str())) else { return };
    let prefix = format!("{name}.takeover-");
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            if e.file_name().to_str().is_some_and(|n| n.starts_with(&prefix)) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_claim_wins_and_a_dead_workers_claim_is_taken_over() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("runs/a/run-0.claim");
        let day = Duration::from_secs(86_400);
        assert_eq!(try_claim(&p, day).unwrap(), Outcome::Claimed);
        // This process holds it and runs: the second attempt is refused.
        assert!(matches!(try_claim(&p, day).unwrap(), Outcome::Taken(c) if c.pid == std::process::id()));
        release(&p);
        assert!(!p.exists());
        // A claim of a process that does not run on this host is stale.
        let dead = Claim { host: host_name(), pid: u32::MAX - 1, start: now() };
        std::fs::write(&p, serde_json::to_string(&dead).unwrap()).unwrap();
        assert_eq!(try_claim(&p, day).unwrap(), Outcome::Claimed);
        release(&p);
        // Another host's claim: taken over only past the limit.
        let far = Claim { host: "elsewhere".into(), pid: 1, start: now() - 100 };
        std::fs::write(&p, serde_json::to_string(&far).unwrap()).unwrap();
        assert!(matches!(try_claim(&p, day).unwrap(), Outcome::Taken(_)));
        assert_eq!(try_claim(&p, Duration::from_secs(10)).unwrap(), Outcome::Claimed);
        release(&p);
        assert_eq!(std::fs::read_dir(p.parent().unwrap()).unwrap().count(), 0, "takeover files removed");
    }
}
