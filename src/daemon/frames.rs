//! Which files in the capture folder are frames, in which order, and when each is complete.
//!
//! * [`FrameFilter`]: file-name globs (case-insensitive `*`/`?`), minus hidden (`.*`) and
//!   temporary (`*.tmp`, `*.part`, `*~`) names, which writers use before renaming.
//! * [`natural_cmp`]: `frame_2` before `frame_10` (digit runs compare as numbers).
//! * [`Settler`]: decides when a file is complete, from three kinds of evidence: a
//!   rename into the folder (the writer renamed a finished file), a close-after-write
//!   event followed by a short grace time without change, or, as the fallback for
//!   everything else (NFS, dropped events, other OSes), size and mtime unchanged for the
//!   settle time. It is pure logic over observations, so it is tested without a clock.

use std::cmp::Ordering;
use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant, SystemTime};

/// Which file names are frames.
#[derive(Clone, Debug)]
pub struct FrameFilter {
    patterns: Vec<Vec<char>>,
}

impl FrameFilter {
    /// From glob patterns such as `*.ply`.
    pub fn new(patterns: &[String]) -> Self {
        Self {
            patterns: patterns
                .iter()
                .map(|p| p.to_lowercase().chars().collect())
                .collect(),
        }
    }

    /// True for names that are never frames: hidden files and writers' temporary files.
    pub fn is_ignored(name: &str) -> bool {
        let lower = name.to_lowercase();
        name.starts_with('.')
            || lower.ends_with(".tmp")
            || lower.ends_with(".part")
            || lower.ends_with(".partial")
            || lower.ends_with(".crdownload")
            || name.ends_with('~')
    }

    /// True when `name` (a bare file name) is a frame.
    pub fn accepts(&self, name: &str) -> bool {
        if Self::is_ignored(name) {
            return false;
        }
        let n: Vec<char> = name.to_lowercase().chars().collect();
        self.patterns.iter().any(|p| glob(p, &n))
    }
}

/// Glob match with `*` (any run) and `?` (one character); iterative with backtracking
/// to the last star, linear in practice.
fn glob(p: &[char], s: &[char]) -> bool {
    let (mut pi, mut si) = (0usize, 0usize);
    let mut star: Option<(usize, usize)> = None;
    while si < s.len() {
        if pi < p.len() && (p[pi] == '?' || p[pi] == s[si]) {
            pi += 1;
            si += 1;
        } else if pi < p.len() && p[pi] == '*' {
            star = Some((pi, si));
            pi += 1;
        } else if let Some((sp, ss)) = star {
            pi = sp + 1;
            si = ss + 1;
            star = Some((sp, ss + 1));
        } else {
            return false;
        }
    }
    while pi < p.len() && p[pi] == '*' {
        pi += 1;
    }
    pi == p.len()
}

/// Natural order of file names: runs of ASCII digits compare by value (then by length,
/// so `01` and `1` still have a fixed order), everything else by character.
pub fn natural_cmp(a: &str, b: &str) -> Ordering {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    let (mut i, mut j) = (0usize, 0usize);
    while i < a.len() && j < b.len() {
        if a[i].is_ascii_digit() && b[j].is_ascii_digit() {
            let si = i;
            while i < a.len() && a[i].is_ascii_digit() {
                i += 1;
            }
            let sj = j;
            while j < b.len() && b[j].is_ascii_digit() {
                j += 1;
            }
            let da = trim_zeros(&a[si..i]);
            let db = trim_zeros(&b[sj..j]);
            let ord = da
                .len()
                .cmp(&db.len())
                .then_with(|| da.cmp(db))
                .then_with(|| (i - si).cmp(&(j - sj)));
            if ord != Ordering::Equal {
                return ord;
            }
        } else {
            let ord = a[i].cmp(&b[j]);
            if ord != Ordering::Equal {
                return ord;
            }
            i += 1;
            j += 1;
        }
    }
    (a.len() - i).cmp(&(b.len() - j))
}

fn trim_zeros(d: &[u8]) -> &[u8] {
    let k = d.iter().position(|&c| c != b'0').unwrap_or(d.len());
    &d[k..]
}

/// Size and mtime of a file, as seen by one `stat`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Stamp {
    /// Bytes.
    pub size: u64,
    /// Modification time.
    pub mtime: Option<SystemTime>,
}

impl Stamp {
    /// Stat `path`; `None` when it is gone or not a regular file.
    pub fn of(path: &Path) -> Option<Stamp> {
        let m = std::fs::metadata(path).ok()?;
        m.is_file().then(|| Stamp {
            size: m.len(),
            mtime: m.modified().ok(),
        })
    }
}

#[derive(Clone, Debug)]
struct Pending {
    stamp: Stamp,
    /// When `stamp` was first seen unchanged.
    since: Instant,
    /// A close-after-write event arrived at this time, with no change seen since.
    closed_at: Option<Instant>,
    /// The file was renamed into the folder (finished by convention).
    renamed: bool,
}

/// Settle-time knobs.
#[derive(Clone, Copy, Debug)]
pub struct SettleParams {
    /// Unchanged this long counts as complete.
    pub settle: Duration,
    /// After a close-after-write event, unchanged this long counts as complete.
    pub close_grace: Duration,
}

/// Tracks candidate files until they are complete. Names are bare file names.
#[derive(Debug)]
pub struct Settler {
    params: SettleParams,
    pending: BTreeMap<String, Pending>,
}

impl Settler {
    /// Empty.
    pub fn new(params: SettleParams) -> Self {
        Self {
            params,
            pending: BTreeMap::new(),
        }
    }

    /// Files being watched.
    pub fn pending(&self) -> usize {
        self.pending.len()
    }

    /// Names being watched.
    pub fn names(&self) -> Vec<String> {
        self.pending.keys().cloned().collect()
    }

    /// True when `name` is being watched.
    pub fn contains(&self, name: &str) -> bool {
        self.pending.contains_key(name)
    }

    /// A stat of `name` at `now` (from a scan or an event). A changed stamp restarts
    /// the clock and forgets an earlier close event (the writer wrote again).
    pub fn observe(&mut self, name: &str, stamp: Stamp, now: Instant) {
        match self.pending.get_mut(name) {
            Some(p) if p.stamp == stamp => {}
            Some(p) => {
                p.stamp = stamp;
                p.since = now;
                p.closed_at = None;
                p.renamed = false;
            }
            None => {
                self.pending.insert(
                    name.to_string(),
                    Pending {
                        stamp,
                        since: now,
                        closed_at: None,
                        renamed: false,
                    },
                );
            }
        }
    }

    /// A file found at start-up whose mtime is older than the settle time is complete
    /// already: no need to wait.
    pub fn observe_old(&mut self, name: &str, stamp: Stamp, now: Instant) {
        let age = stamp
            .mtime
            .and_then(|m| SystemTime::now().duration_since(m).ok())
            .unwrap_or_default();
        self.observe(name, stamp, now);
        if age >= self.params.settle {
            if let Some(p) = self.pending.get_mut(name) {
                p.since = now.checked_sub(self.params.settle).unwrap_or(p.since);
            }
        }
    }

    /// A close-after-write event for `name` with the stamp right after it.
    pub fn closed(&mut self, name: &str, stamp: Stamp, now: Instant) {
        self.observe(name, stamp, now);
        if let Some(p) = self.pending.get_mut(name) {
            p.closed_at = Some(now);
        }
    }

    /// A rename into the folder produced `name` (write-then-rename writer).
    pub fn renamed(&mut self, name: &str, stamp: Stamp, now: Instant) {
        self.observe(name, stamp, now);
        if let Some(p) = self.pending.get_mut(name) {
            p.renamed = true;
        }
    }

    /// The file is gone (removed or renamed away).
    pub fn forget(&mut self, name: &str) {
        self.pending.remove(name);
    }

    /// Take the files that are complete at `now`, in natural order. Empty files count as
    /// complete only after ten settle times (a writer may have created and not yet
    /// written them).
    pub fn take_ready(&mut self, now: Instant) -> Vec<String> {
        let SettleParams {
            settle,
            close_grace,
        } = self.params;
        let mut ready: Vec<String> = self
            .pending
            .iter()
            .filter(|(_, p)| {
                let quiet = now.saturating_duration_since(p.since);
                if p.stamp.size == 0 {
                    return quiet >= settle * 10;
                }
                p.renamed
                    || p.closed_at
                        .is_some_and(|c| now.saturating_duration_since(c) >= close_grace)
                    || quiet >= settle
            })
            .map(|(n, _)| n.clone())
            .collect();
        for n in &ready {
            self.pending.remove(n);
        }
        ready.sort_by(|a, b| natural_cmp(a, b));
        ready
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn natural_sort_orders_numbers_by_value() {
        let mut v = vec![
            "frame_10.ply",
            "frame_2.ply",
            "frame_1.ply",
            "frame_010.ply",
            "a.ply",
            "frame_2b.ply",
            "frame_100.ply",
        ];
        v.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(
            v,
            vec![
                "a.ply",
                "frame_1.ply",
                "frame_2.ply",
                "frame_2b.ply",
                "frame_10.ply",
                "frame_010.ply",
                "frame_100.ply"
            ]
        );
        assert_eq!(natural_cmp("x9", "x10"), Ordering::Less);
        assert_eq!(natural_cmp("x", "x"), Ordering::Equal);
        assert_eq!(natural_cmp("x", "x1"), Ordering::Less);
    }

    #[test]
    fn filter_takes_patterns_and_drops_hidden_and_temporary_files() {
        let f = FrameFilter::new(&["*.ply".into(), "*.obj".into(), "scan_??.off".into()]);
        assert!(f.accepts("frame_1.ply"));
        assert!(f.accepts("FRAME_1.PLY"), "case-insensitive");
        assert!(f.accepts("x.obj"));
        assert!(f.accepts("scan_01.off"));
        assert!(!f.accepts("scan_001.off"));
        assert!(!f.accepts("frame.stl"));
        assert!(!f.accepts(".frame_1.ply"), "hidden");
        assert!(!f.accepts("frame_1.ply.tmp"));
        assert!(!f.accepts("frame_1.ply.part"));
        assert!(!f.accepts("frame_1.ply~"));
        assert!(!f.accepts("frame.plyx"));
        let star = FrameFilter::new(&["*".into()]);
        assert!(star.accepts("anything"));
        assert!(!star.accepts("x.tmp"));
    }

    fn stamp(size: u64) -> Stamp {
        Stamp { size, mtime: None }
    }

    fn params() -> SettleParams {
        SettleParams {
            settle: Duration::from_millis(1000),
            close_grace: Duration::from_millis(100),
        }
    }

    #[test]
    fn settle_time_fallback_waits_for_a_quiet_file() {
        let t0 = Instant::now();
        let ms = |m: u64| t0 + Duration::from_millis(m);
        let mut s = Settler::new(params());
        s.observe("a.ply", stamp(10), t0);
        assert!(s.take_ready(ms(900)).is_empty());
        s.observe("a.ply", stamp(20), ms(900)); // still growing
        assert!(s.take_ready(ms(1500)).is_empty());
        s.observe("a.ply", stamp(20), ms(1500));
        assert_eq!(s.take_ready(ms(1900)), vec!["a.ply".to_string()]);
        assert_eq!(s.pending(), 0);
    }

    #[test]
    fn close_event_is_fast_path_but_a_later_write_cancels_it() {
        let t0 = Instant::now();
        let ms = |m: u64| t0 + Duration::from_millis(m);
        let mut s = Settler::new(params());
        s.closed("b.ply", stamp(5), t0);
        assert!(s.take_ready(ms(50)).is_empty(), "grace time");
        // The writer reopened and appended: the close no longer counts.
        s.observe("b.ply", stamp(9), ms(60));
        assert!(s.take_ready(ms(200)).is_empty());
        s.closed("b.ply", stamp(9), ms(300));
        assert_eq!(s.take_ready(ms(400)), vec!["b.ply".to_string()]);
    }

    #[test]
    fn renamed_files_are_ready_at_once_in_natural_order() {
        let t0 = Instant::now();
        let mut s = Settler::new(params());
        s.renamed("f_10.ply", stamp(5), t0);
        s.renamed("f_9.ply", stamp(5), t0);
        s.observe("f_8.ply", stamp(5), t0);
        assert_eq!(
            s.take_ready(t0),
            vec!["f_9.ply".to_string(), "f_10.ply".to_string()]
        );
        assert!(s.contains("f_8.ply"));
        s.forget("f_8.ply");
        assert_eq!(s.pending(), 0);
    }

    #[test]
    fn empty_files_wait_ten_settle_times() {
        let t0 = Instant::now();
        let mut s = Settler::new(params());
        s.closed("e.ply", stamp(0), t0);
        assert!(s.take_ready(t0 + Duration::from_millis(5000)).is_empty());
        assert_eq!(s.take_ready(t0 + Duration::from_millis(10_000)).len(), 1);
    }
}
