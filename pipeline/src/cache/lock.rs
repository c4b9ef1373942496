//! Per-key locks between processes sharing one results directory, on one host or on several
//! (a cluster's shared file system).
//!
//! A lock is a file created with `create_new` (atomic on POSIX file systems) holding the
//! owner's pid, its start time from `/proc/<pid>/stat` and its host name. A lock of this host
//! whose owner is gone (no `/proc/<pid>`, or a different start time: the pid was reused) is
//! stale and is broken. Another host's processes cannot be seen, so every held lock is
//! touched every [`HEARTBEAT_EVERY`] by its process, and another host's lock is stale only
//! when it has not been touched for [`FOREIGN_STALE_AFTER`].
//! Breaking happens under a short-lived `<lock>.break` guard and re-reads the lock under it,
//! so two processes that both saw the same stale lock cannot remove each other's fresh locks.
//! A process killed with SIGKILL leaves its lock files behind; the next process breaks them.

use std::fs::OpenOptions;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, Once};
use std::time::{Duration, Instant, SystemTime};

use crate::error::{Error, Result};

/// How long a lock file without a readable owner may exist before it counts as stale (the
/// owner writes its pid right after creating the file).
const UNREADABLE_GRACE: Duration = Duration::from_secs(5);

/// Poll interval while waiting for another process's lock.
const POLL: Duration = Duration::from_millis(50);

/// How often a process touches the locks it holds (their mtime is its heartbeat).
pub const HEARTBEAT_EVERY: Duration = Duration::from_secs(30);
/// Another host's lock untouched this long belongs to a process that is gone.
pub const FOREIGN_STALE_AFTER: Duration = Duration::from_secs(300);

/// The locks this process holds, touched by the heartbeat thread.
static HELD: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
static HEARTBEAT: Once = Once::new();

fn hold(path: &Path) {
    HELD.lock()
        .unwrap_or_else(|e| e.into_inner())
        .push(path.to_path_buf());
    HEARTBEAT.call_once(|| {
        std::thread::spawn(|| loop {
            std::thread::sleep(HEARTBEAT_EVERY);
            touch_held_locks();
        });
    });
}

fn release(path: &Path) {
    let mut held = HELD.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(k) = held.iter().position(|p| p == path) {
        held.swap_remove(k);
    }
}

/// Sets the mtime of every lock this process holds to now (the heartbeat's beat).
pub fn touch_held_locks() {
    let held = HELD.lock().unwrap_or_else(|e| e.into_inner()).clone();
    for path in held {
        let _ = OpenOptions::new()
            .write(true)
            .open(&path)
            .and_then(|f| f.set_modified(SystemTime::now()));
    }
}

/// This host's name (`/proc/sys/kernel/hostname`, else `/etc/hostname`, else "localhost").
fn host_name() -> String {
    ["/proc/sys/kernel/hostname", "/etc/hostname"]
        .iter()
        .find_map(|p| {
            let t = std::fs::read_to_string(p).ok()?;
            let t = t.trim();
            (!t.is_empty() && !t.contains(char::is_whitespace)).then(|| t.to_owned())
        })
        .unwrap_or_else(|| "localhost".to_owned())
}

/// A held lock; removed on drop.
#[derive(Debug)]
pub struct KeyLock {
    path: PathBuf,
}

/// Identity of a process: pid, kernel start time (clock ticks since boot) and host (None in
/// locks written before hosts were recorded: this host).
#[derive(Clone, Debug, PartialEq, Eq)]
struct Owner {
    pid: u32,
    start_ticks: u64,
    host: Option<String>,
}

fn start_ticks(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Field 2 (comm) is parenthesised and may contain spaces; fields after the last ')'.
    let rest = &stat[stat.rfind(')')? + 2..];
    // rest starts at field 3 (state); starttime is field 22 → index 19 here.
    rest.split_whitespace().nth(19)?.parse().ok()
}

fn me() -> Owner {
    let pid = std::process::id();
    Owner {
        pid,
        start_ticks: start_ticks(pid).unwrap_or(0),
        host: Some(host_name()),
    }
}

fn parse_owner(text: &str) -> Option<Owner> {
    let mut it = text.split_whitespace();
    let pid = it.next()?.parse().ok()?;
    let start_ticks = it.next()?.parse().ok()?;
    let host = it.next().map(str::to_owned);
    Some(Owner {
        pid,
        start_ticks,
        host,
    })
}

/// True when process `pid` exists (or when this system has no `/proc` to tell).
pub fn process_alive(pid: u32) -> bool {
    pid == std::process::id()
        || Path::new(&format!("/proc/{pid}")).exists()
        || !Path::new("/proc/self").exists()
}

/// Whether the owner of the lock at `path` may still be running.
fn owner_alive(owner: &Owner, path: &Path) -> bool {
    if owner.host.as_ref().is_some_and(|h| *h != host_name()) {
        return age_of(path) < FOREIGN_STALE_AFTER;
    }
    if !Path::new(&format!("/proc/{}", owner.pid)).exists() {
        // Without /proc (not Linux) we cannot tell; assume alive.
        return !Path::new("/proc/self").exists();
    }
    match start_ticks(owner.pid) {
        Some(t) => owner.start_ticks == 0 || t == owner.start_ticks,
        None => false,
    }
}

/// Outcome of one attempt to take a lock.
#[derive(Debug)]
pub enum TryLock {
    /// We hold it now.
    Acquired(KeyLock),
    /// A live process holds it (its pid).
    Busy(u32),
}

impl KeyLock {
    /// One attempt: create the lock, or break it if stale and retry once, or report the
    /// live owner.
    pub fn try_acquire(path: &Path) -> Result<TryLock> {
        for _ in 0..3 {
            match OpenOptions::new().write(true).create_new(true).open(path) {
                Ok(mut f) => {
                    let owner = me();
                    let host = owner.host.as_deref().unwrap_or("localhost");
                    f.write_all(format!("{} {} {host}\n", owner.pid, owner.start_ticks).as_bytes())
                        .and_then(|_| f.sync_all())
                        .map_err(|e| Error::io(path, "write lock", e))?;
                    hold(path);
                    return Ok(TryLock::Acquired(KeyLock {
                        path: path.to_path_buf(),
                    }));
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => match read_owner(path) {
                    LockState::Gone => continue,
                    LockState::Held(owner) if owner_alive(&owner, path) => {
                        return Ok(TryLock::Busy(owner.pid))
                    }
                    LockState::Unreadable { age } if age < UNREADABLE_GRACE => {
                        return Ok(TryLock::Busy(0))
                    }
                    _ => break_stale(path)?,
                },
                Err(e) => return Err(Error::io(path, "create lock", e)),
            }
        }
        Ok(TryLock::Busy(0))
    }

    /// Blocks until the lock is ours, calling `on_wait(pid)` once when we first have to wait.
    pub fn acquire(path: &Path, mut on_wait: impl FnMut(u32)) -> Result<KeyLock> {
        let mut waited = false;
        let started = Instant::now();
        loop {
            match Self::try_acquire(path)? {
                TryLock::Acquired(lock) => return Ok(lock),
                TryLock::Busy(pid) => {
                    if !waited {
                        on_wait(pid);
                        waited = true;
                    }
                    // Back off a little for long waits; nothing else depends on the period.
                    let extra = (started.elapsed().as_millis() / 1000).min(10) as u32;
                    std::thread::sleep(POLL * (1 + extra));
                }
            }
        }
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for KeyLock {
    fn drop(&mut self) {
        release(&self.path);
        let _ = std::fs::remove_file(&self.path);
    }
}

enum LockState {
    Gone,
    Held(Owner),
    Unreadable { age: Duration },
}

fn read_owner(path: &Path) -> LockState {
    match std::fs::read_to_string(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => LockState::Gone,
        Ok(text) => match parse_owner(&text) {
            Some(owner) => LockState::Held(owner),
            None => LockState::Unreadable { age: age_of(path) },
        },
        Err(_) => LockState::Unreadable { age: age_of(path) },
    }
}

fn age_of(path: &Path) -> Duration {
    std::fs::metadata(path)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| SystemTime::now().duration_since(t).ok())
        .unwrap_or_default()
}

/// Removes a stale lock under the `.break` guard, re-checking staleness under it.
fn break_stale(path: &Path) -> Result<()> {
    let guard = path.with_extension("lock.break");
    match OpenOptions::new().write(true).create_new(true).open(&guard) {
        Ok(_) => {
            let stale = match read_owner(path) {
                LockState::Gone => false,
                LockState::Held(owner) => !owner_alive(&owner, path),
                LockState::Unreadable { age } => age >= UNREADABLE_GRACE,
            };
            if stale {
                let _ = std::fs::remove_file(path);
            }
            let _ = std::fs::remove_file(&guard);
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
            // Someone else is breaking it; a guard left by a killed breaker expires.
            if age_of(&guard) > UNREADABLE_GRACE {
                let _ = std::fs::remove_file(&guard);
            }
            std::thread::sleep(POLL);
            Ok(())
        }
        Err(e) => Err(Error::io(&guard, "create lock guard", e)),
    }
}

/// True if the lock file at `path` belongs to a process that is gone (used by `clean`).
pub fn is_stale(path: &Path) -> bool {
    match read_owner(path) {
        LockState::Gone => false,
        LockState::Held(owner) => !owner_alive(&owner, path),
        LockState::Unreadable { age } => age >= UNREADABLE_GRACE,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn age_to(path: &Path, mtime: SystemTime) {
        let f = OpenOptions::new().write(true).open(path).unwrap();
        f.set_modified(mtime).unwrap();
    }

    #[test]
    fn another_hosts_lock_is_held_while_it_beats_and_broken_when_it_stops() {
        let dir = std::env::temp_dir().join(format!("granrheo-lock-host-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("k.lock");
        // pid 1 lives here too: only the host says it is someone else's.
        std::fs::write(&path, "1 12345 some-other-node\n").unwrap();
        assert!(matches!(
            KeyLock::try_acquire(&path).unwrap(),
            TryLock::Busy(1)
        ));
        assert!(!is_stale(&path));
        let old = SystemTime::now() - FOREIGN_STALE_AFTER - Duration::from_secs(1);
        age_to(&path, old);
        assert!(is_stale(&path));
        let held = match KeyLock::try_acquire(&path).unwrap() {
            TryLock::Acquired(l) => l,
            TryLock::Busy(p) => panic!("a silent foreign lock is stale, got busy({p})"),
        };
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.trim_end().ends_with(&host_name()), "{text}");
        // Our own lock, seen as old, is touched by the heartbeat.
        age_to(&path, old);
        touch_held_locks();
        assert!(age_of(&path) < Duration::from_secs(60));
        drop(held);
        assert!(!path.exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn second_acquire_is_busy_and_stale_locks_are_broken() {
        let dir = std::env::temp_dir().join(format!("granrheo-lock-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("k.lock");
        let held = match KeyLock::try_acquire(&path).unwrap() {
            TryLock::Acquired(l) => l,
            TryLock::Busy(_) => panic!("fresh lock must be acquired"),
        };
        assert!(
            matches!(KeyLock::try_acquire(&path).unwrap(), TryLock::Busy(p) if p == std::process::id())
        );
        drop(held);
        assert!(!path.exists());
        // A lock of a pid that cannot exist (above pid_max) is stale.
        std::fs::write(&path, "4194305 1\n").unwrap();
        assert!(is_stale(&path));
        assert!(matches!(
            KeyLock::try_acquire(&path).unwrap(),
            TryLock::Acquired(_)
        ));
        // Same pid as ours but another start time: the pid was reused, stale.
        std::fs::write(&path, format!("{} 1\n", std::process::id())).unwrap();
        assert!(is_stale(&path));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
