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
        Claim::mine_at(SystemTime::now())
    }

    fn mine_at(now: SystemTime) -> Claim {
        Claim { host: host_name(), pid: std::process::id(), start: secs(now) }
    }

    /// Whether the claim's worker is gone: its host is this one and its pid
    /// does not run, or the claim is older than `stale_after`.
    pub fn is_stale(&self, stale_after: Duration) -> bool {
        self.is_stale_at(SystemTime::now(), stale_after)
    }

    fn is_stale_at(&self, now: SystemTime, stale_after: Duration) -> bool {
        if secs(now).saturating_sub(self.start) > stale_after.as_secs() {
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
    /// Another live worker holds it (a claim still being written shows as
    /// host `?`, pid 0).
    Taken(Claim),
    /// The claim vanished twice between this worker's attempt to create it
    /// and its reading it: other workers are claiming and releasing the run
    /// (finishing it); it is left to them.
    Vanished,
}

/// Why a claim could not be made or read: any error but "it exists" (which
/// means another worker has the run), with the path and the OS error. The
/// worker stops: a directory it cannot write would otherwise make it skip
/// every run as taken.
#[derive(Debug, thiserror::Error)]
#[error("{}: could not {doing}: {source}", path.display())]
pub struct ClaimError {
    /// The claim, takeover file or directory.
    pub path: PathBuf,
    /// What was being done.
    pub doing: &'static str,
    /// The OS error.
    pub source: std::io::Error,
}

/// How long a claim that does not parse (created, not yet written) is left
/// to its worker: past this age, it died between creating and writing it.
pub const HALF_WRITTEN: Duration = Duration::from_secs(60);

fn secs(t: SystemTime) -> u64 {
    t.duration_since(UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0)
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

/// The takeover file of the claim whose text is `text`: FNV-1a 64 of the
/// text, so that every worker (of any version) judging the same stale claim
/// names the same file.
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
/// Only "the claim exists" means another worker has it; any other error
/// creating or reading the claim is a [`ClaimError`]. A claim that vanishes
/// between our attempt and our reading it (its run finished) is tried once
/// more.
pub fn try_claim(path: &Path, stale_after: Duration) -> Result<Outcome, ClaimError> {
    try_claim_with(path, stale_after, SystemTime::now(), &mut |p| std::fs::read_to_string(p))
}

/// [`try_claim`] at time `now`, reading claims with `read` (the tests'
/// clock and the moment a claim vanishes).
fn try_claim_with(
    path: &Path,
    stale_after: Duration,
    now: SystemTime,
    read: &mut dyn FnMut(&Path) -> std::io::Result<String>,
) -> Result<Outcome, ClaimError> {
    let fail = |doing: &'static str, path: &Path| {
        let path = path.to_path_buf();
        move |source| ClaimError { path, doing, source }
    };
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(fail("create the claim's directory", dir))?;
    }
    let mine = serde_json::to_string(&Claim::mine_at(now)).expect("serialisable");
    let mut vanished = false;
    let mut took_over = false;
    loop {
        if create_exclusive(path, &mine).map_err(fail("create the claim", path))? {
            return Ok(Outcome::Claimed);
        }
        let read_claim = match read(path) {
            Ok(text) => {
                // A claim being written (created, not yet filled) is stale
                // only after a minute: its worker died between creating and
                // writing it.
                match serde_json::from_str::<Claim>(&text) {
                    Ok(c) => {
                        let stale = c.is_stale_at(now, stale_after);
                        Ok((text, c, stale))
                    }
                    Err(_) => std::fs::metadata(path).and_then(|m| m.modified()).map(|modified| {
                        let age = now.duration_since(modified).unwrap_or(Duration::ZERO);
                        (text, Claim { host: "?".into(), pid: 0, start: secs(now) }, age > HALF_WRITTEN)
                    }),
                }
            }
            Err(e) => Err(e),
        };
        let (text, theirs, stale) = match read_claim {
            Ok(x) => x,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                if vanished {
                    return Ok(Outcome::Vanished);
                }
                vanished = true;
                continue;
            }
            Err(e) => return Err(fail("read the claim", path)(e)),
        };
        if !stale || took_over {
            return Ok(Outcome::Taken(theirs));
        }
        let takeover = takeover_path(path, &text);
        if !create_exclusive(&takeover, &mine).map_err(fail("create the takeover file", &takeover))? {
            // Another worker is taking it over.
            return Ok(Outcome::Taken(theirs));
        }
        took_over = true;
        // Ours alone: only the takeover's creator removes this claim, and
        // only if it is still the stale one.
        match read(path) {
            Ok(now_text) if now_text == text => match std::fs::remove_file(path) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                    return Err(fail("remove the stale claim", path)(e))
                }
                _ => {}
            },
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(fail("read the claim", path)(e)),
            _ => {}
        }
    }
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
    use std::io::ErrorKind;

    const DAY: Duration = Duration::from_secs(86_400);

    fn now() -> u64 {
        secs(SystemTime::now())
    }

    fn text(c: &Claim) -> String {
        serde_json::to_string(c).unwrap()
    }

    /// A claim of this host by a pid that does not run: stale.
    fn dead() -> Claim {
        Claim { host: host_name(), pid: u32::MAX - 1, start: now() }
    }

    #[test]
    fn one_claim_wins_and_a_dead_workers_claim_is_taken_over() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("runs/a/run-0.claim");
        assert_eq!(try_claim(&p, DAY).unwrap(), Outcome::Claimed);
        let held: Claim = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
        assert_eq!((held.host.as_str(), held.pid), (host_name().as_str(), std::process::id()));
        assert!(held.start.abs_diff(now()) <= 5, "{held:?}");
        // This process holds it and runs: the second attempt is refused.
        assert!(matches!(try_claim(&p, DAY).unwrap(), Outcome::Taken(c) if c.pid == std::process::id()));
        release(&p);
        assert!(!p.exists());
        // A claim of a process that does not run on this host is stale.
        std::fs::write(&p, text(&dead())).unwrap();
        assert_eq!(try_claim(&p, DAY).unwrap(), Outcome::Claimed);
        release(&p);
        // Another host's claim: taken over only past the limit.
        let far = Claim { host: "elsewhere".into(), pid: 1, start: now() - 100 };
        std::fs::write(&p, text(&far)).unwrap();
        assert!(matches!(try_claim(&p, DAY).unwrap(), Outcome::Taken(c) if c == far));
        assert_eq!(try_claim(&p, Duration::from_secs(10)).unwrap(), Outcome::Claimed);
        release(&p);
        assert_eq!(std::fs::read_dir(p.parent().unwrap()).unwrap().count(), 0, "takeover files removed");
    }

    /// Only "it exists" means taken: an error creating the claim, reading
    /// it, creating the takeover file or removing the stale claim is an
    /// error naming the path and what was done (issue 34). Run as root,
    /// permissions deny nothing: names too long and a directory in the
    /// claim's place make the errors.
    #[test]
    fn every_other_error_stops_the_worker_naming_the_path() {
        let dir = tempfile::tempdir().unwrap();
        let long = dir.path().join("x".repeat(300));
        let e = try_claim(&long, DAY).unwrap_err();
        assert_eq!((e.doing, e.path.as_path()), ("create the claim", long.as_path()));
        assert_ne!(e.source.kind(), ErrorKind::AlreadyExists);
        assert!(e.to_string().starts_with(&format!("{}: could not create the claim: ", long.display())), "{e}");
        // Its directory cannot be made: a file is in its place.
        std::fs::write(dir.path().join("file"), "").unwrap();
        let e = try_claim(&dir.path().join("file/run-0.claim"), DAY).unwrap_err();
        assert_eq!((e.doing, e.path), ("create the claim's directory", dir.path().join("file")));
        // A directory where the claim is: it exists, and cannot be read.
        let p = dir.path().join("run-0.claim");
        std::fs::create_dir(&p).unwrap();
        let e = try_claim(&p, DAY).unwrap_err();
        assert_eq!((e.doing, e.source.kind()), ("read the claim", ErrorKind::IsADirectory));
        // ... nor removed, when read as a stale claim.
        let stale = text(&dead());
        let e = try_claim_with(&p, DAY, SystemTime::now(), &mut |_| Ok(stale.clone())).unwrap_err();
        assert_eq!((e.doing, e.path.as_path()), ("remove the stale claim", p.as_path()));
        // A stale claim whose takeover file's name is too long.
        let p = dir.path().join(format!("{}.claim", "r".repeat(240)));
        std::fs::write(&p, &stale).unwrap();
        let e = try_claim(&p, DAY).unwrap_err();
        assert_eq!((e.doing, e.path), ("create the takeover file", takeover_path(&p, &stale)));
        assert_eq!(std::fs::read_to_string(&p).unwrap(), stale, "the stale claim stays");
    }

    /// A claim released between our attempt and our reading it is tried
    /// once more, and claimed; one that vanishes twice is left to the
    /// workers that come and go.
    #[test]
    fn a_vanished_claim_is_tried_once_more() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("run-0.claim");
        let other = Claim { host: "elsewhere".into(), pid: 1, start: now() };
        for half_written in [false, true] {
            std::fs::write(&p, text(&other)).unwrap();
            let mut reads = 0;
            let outcome = try_claim_with(&p, DAY, SystemTime::now(), &mut |path| {
                reads += 1;
                std::fs::remove_file(path).unwrap();
                // Half-written: read empty, then gone before its age is read.
                if half_written {
                    Ok(String::new())
                } else {
                    Err(ErrorKind::NotFound.into())
                }
            })
            .unwrap();
            assert_eq!((outcome, reads), (Outcome::Claimed, 1), "half-written: {half_written}");
            release(&p);
        }
        std::fs::write(&p, text(&other)).unwrap();
        let mut reads = 0;
        let outcome = try_claim_with(&p, DAY, SystemTime::now(), &mut |_| {
            reads += 1;
            Err(ErrorKind::NotFound.into())
        });
        assert_eq!((outcome.unwrap(), reads), (Outcome::Vanished, 2));
        assert_eq!(std::fs::read_to_string(&p).unwrap(), text(&other), "not ours to remove");
    }

    /// A claim that does not parse (its worker created it and has not yet
    /// written it) is its worker's for [`HALF_WRITTEN`] after its file's
    /// time, and stale after; a claim that parses is stale past
    /// `stale_after` from its start, not at it.
    #[test]
    fn the_half_written_and_stale_limits_hold_at_their_boundaries() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("run-0.claim");
        let t = UNIX_EPOCH + Duration::from_secs(1_800_000_000);
        let read = &mut |path: &Path| std::fs::read_to_string(path);
        for (age, claimed) in
            [(Duration::ZERO, false), (HALF_WRITTEN, false), (HALF_WRITTEN + Duration::from_millis(1), true)]
        {
            std::fs::File::create(&p).unwrap().set_modified(t).unwrap();
            let outcome = try_claim_with(&p, DAY, t + age, read).unwrap();
            if claimed {
                assert_eq!(outcome, Outcome::Claimed, "{age:?}");
                let mine: Claim = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
                assert_eq!(mine.start, secs(t + age), "claimed at the clock's time");
            } else {
                let placeholder = Claim { host: "?".into(), pid: 0, start: secs(t + age) };
                assert_eq!(outcome, Outcome::Taken(placeholder), "{age:?}");
            }
            release(&p);
        }
        // A file from the future (clocks apart) is not yet stale.
        std::fs::File::create(&p).unwrap().set_modified(t + DAY).unwrap();
        assert!(matches!(try_claim_with(&p, DAY, t, read).unwrap(), Outcome::Taken(_)));
        release(&p);
        let far = Claim { host: "elsewhere".into(), pid: 1, start: secs(t) };
        let limit = Duration::from_secs(100);
        for (after, claimed) in [(0, false), (100, false), (101, true)] {
            std::fs::write(&p, text(&far)).unwrap();
            let outcome = try_claim_with(&p, limit, t + Duration::from_secs(after), read).unwrap();
            assert_eq!(outcome == Outcome::Claimed, claimed, "{after} s: {outcome:?}");
            release(&p);
        }
    }

    /// Taking over is exclusive: a stale claim whose takeover file exists is
    /// another worker's to take; a claim that changed since it was judged
    /// stale is not removed; a second stale claim right after a takeover is
    /// left (the loop ends).
    #[test]
    fn taking_over_is_exclusive_and_removes_only_the_stale_claim() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("run-0.claim");
        let stale = text(&dead());
        std::fs::write(&p, &stale).unwrap();
        std::fs::write(takeover_path(&p, &stale), "").unwrap();
        assert!(matches!(try_claim(&p, DAY).unwrap(), Outcome::Taken(c) if c == dead()));
        assert_eq!(std::fs::read_to_string(&p).unwrap(), stale);
        release(&p);
        // Judged stale, then rewritten by a live worker before we remove it.
        let live = Claim { host: "elsewhere".into(), pid: 7, start: now() };
        std::fs::write(&p, &stale).unwrap();
        let mut texts = vec![stale.clone(), text(&live), text(&live)].into_iter();
        let outcome = try_claim_with(&p, DAY, SystemTime::now(), &mut |_| Ok(texts.next().unwrap())).unwrap();
        assert_eq!(outcome, Outcome::Taken(live.clone()));
        assert!(p.exists(), "a claim not the stale one is not removed");
        release(&p);
        // The stale claim gone before ours removes it (another taker was
        // faster, then released): claimed; any other error reading it then
        // stops the worker.
        std::fs::write(&p, &stale).unwrap();
        let mut reads = 0;
        let outcome = try_claim_with(&p, DAY, SystemTime::now(), &mut |path| {
            reads += 1;
            if reads == 1 {
                return Ok(stale.clone());
            }
            std::fs::remove_file(path).unwrap();
            Err(ErrorKind::NotFound.into())
        });
        assert_eq!((outcome.unwrap(), reads), (Outcome::Claimed, 2));
        release(&p);
        std::fs::write(&p, &stale).unwrap();
        let mut reads = 0;
        let e = try_claim_with(&p, DAY, SystemTime::now(), &mut |_| {
            reads += 1;
            if reads == 1 {
                return Ok(stale.clone());
            }
            Err(ErrorKind::PermissionDenied.into())
        })
        .unwrap_err();
        assert_eq!((e.doing, e.source.kind(), reads), ("read the claim", ErrorKind::PermissionDenied, 2));
        assert_eq!(std::fs::read_to_string(&p).unwrap(), stale, "not removed unread");
        release(&p);
        // Read as the stale one, then gone before ours removes it: claimed.
        std::fs::write(&p, &stale).unwrap();
        let mut reads = 0;
        let outcome = try_claim_with(&p, DAY, SystemTime::now(), &mut |path| {
            reads += 1;
            if reads == 2 {
                std::fs::remove_file(path).unwrap();
            }
            Ok(stale.clone())
        });
        assert_eq!((outcome.unwrap(), reads), (Outcome::Claimed, 2));
        release(&p);
        // Another stale claim (another text) after ours took one over.
        let other_dead = Claim { pid: u32::MAX - 2, ..dead() };
        std::fs::write(&p, &stale).unwrap();
        let mut texts = vec![stale.clone(), text(&live), text(&other_dead), text(&other_dead)].into_iter();
        let outcome = try_claim_with(&p, DAY, SystemTime::now(), &mut |_| Ok(texts.next().unwrap())).unwrap();
        assert_eq!(outcome, Outcome::Taken(other_dead));
        assert!(p.exists());
        release(&p);
    }

    /// A zombie's claim is stale: it has exited, only its parent has not
    /// reaped it.
    #[test]
    fn a_zombie_workers_claim_is_stale() {
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let pid = child.id();
        let deadline = std::time::Instant::now() + Duration::from_secs(5);
        while process_runs(pid) && std::time::Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(5));
        }
        let zombie = Claim { host: host_name(), pid, start: now() };
        assert!(zombie.is_stale(DAY), "pid {pid} has exited");
        assert!(!Claim { pid: std::process::id(), ..zombie.clone() }.is_stale(DAY));
        assert!(!Claim { host: "elsewhere".into(), ..zombie }.is_stale(DAY), "another host's pid is not looked up");
        child.wait().unwrap();
    }

    /// Release removes the claim and its takeover files, nothing else of
    /// the run's directory; the takeover file's name is FNV-1a of the
    /// claim's text, the same for every worker of every version.
    #[test]
    fn release_removes_the_claim_and_its_takeover_files_only() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("run-0.claim");
        assert_eq!(takeover_path(&p, ""), dir.path().join("run-0.claim.takeover-cbf29ce484222325"));
        assert_eq!(takeover_path(&p, "a"), dir.path().join("run-0.claim.takeover-af63dc4c8601ec8c"));
        for name in ["run-0.claim", "run-0.claim.takeover-1", "run-0.claim.takeover-2", "run-0.csv", "run-1.claim"] {
            std::fs::write(dir.path().join(name), "").unwrap();
        }
        release(&p);
        let mut left: Vec<String> =
            std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
        left.sort();
        assert_eq!(left, ["run-0.csv", "run-1.claim"]);
        // The host is the kernel's.
        let kernel = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap();
        assert_eq!(host_name(), kernel.trim());
    }
}
