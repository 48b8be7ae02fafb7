//! The tracker's restart state in `OUT/state/`, committed atomically after every frame.
//!
//! * `state.json` ([`State`]): counters, track state, the committed lengths of
//!   `tracks.csv` and `processed.log`, and the names of the shape blobs. Replaced by
//!   rename: this is the commit point of a frame.
//! * `processed.log`: one frame file name per line, appended before the commit (so the
//!   state file stays small however long the run); bytes past the committed length are
//!   cut on start-up.
//! * `reference.bin`, `prev-<frame>.bin`: the reference's and the last good frame's mesh
//!   and spectrum (see `processor::write_mesh`), written before the commit that names them
//!   and deleted once no commit names them. Restoring the previous frame from its saved
//!   spectrum (rather than re-solving) is what makes a restarted run bit-identical to an
//!   uninterrupted one: the next frame warm-starts from exactly the same basis.
//!
//! Commit order for a frame: outputs (frame JSON, PLY, CSV rows) -> blob -> processed.log
//! line -> `state.json` rename -> delete the old blob. A kill at any point leaves either
//! the old commit (the frame is processed again, its outputs overwritten / truncated and
//! re-appended, so nothing is doubled) or the new one.

use std::collections::HashSet;
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufRead, BufReader, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::export::{write_atomic, write_json_atomic, ExportError, FailedEntry};
use crate::tracks::TrackState;

/// Schema tag of `state.json`.
pub const STATE_SCHEMA: &str = "hkt-track/state/1";

/// A saved shape: blob file (in `OUT/state`) and the frame file it came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShapeRef {
    /// Blob file name.
    pub blob: String,
    /// The mesh file it was computed from.
    pub source: String,
}

/// Everything needed to resume.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// [`STATE_SCHEMA`].
    pub schema: String,
    /// Fingerprint of the output-relevant config (a restart with another is refused).
    pub config_fingerprint: String,
    /// [`crate::OUTPUT_REVISION`] of the build that started this folder (0: a folder
    /// from before revisions were recorded); a restart by another revision is refused.
    #[serde(default)]
    pub output_revision: u32,
    /// [`crate::producer`] of that build, for the refusal's message.
    #[serde(default)]
    pub producer: String,
    /// Next frame index.
    pub next_frame: u64,
    /// Good frames committed.
    pub good_frames: u64,
    /// Committed length of `OUT/tracks.csv`.
    pub csv_len: u64,
    /// Committed length of `processed.log`.
    pub processed_len: u64,
    /// Track chaining state.
    pub tracks: TrackState,
    /// The reference shape, once known.
    pub reference: Option<ShapeRef>,
    /// The last good frame.
    pub previous: Option<ShapeRef>,
    /// Failed frames so far.
    pub failed: Vec<FailedEntry>,
    /// Sum and count of Eq. 8 errors to the previous frame (for the summary).
    pub quality_prev: (f64, u64),
    /// Sum and count of Eq. 8 errors to the reference.
    pub quality_ref: (f64, u64),
}

impl State {
    /// Refuses ([`StateError::Refused`], naming `path`) a saved state that this run must
    /// not continue: one made with another output-relevant configuration (`fingerprint`,
    /// [`crate::config::Config::output_fingerprint`]) or by a build of another
    /// [`crate::OUTPUT_REVISION`]; either would mix two kinds of tracks in one folder.
    pub fn check_resumable(&self, fingerprint: &str, path: &Path) -> Result<(), StateError> {
        let refuse = |message: String| {
            Err(StateError::Refused {
                path: path.to_path_buf(),
                message,
            })
        };
        if self.config_fingerprint != fingerprint {
            return refuse(format!(
                "this output folder was made with a different configuration \
                 (fingerprint {} vs {fingerprint}); use another --out or remove it",
                self.config_fingerprint
            ));
        }
        if self.output_revision != crate::OUTPUT_REVISION {
            let maker = if self.producer.is_empty() {
                "an hkt-track from before output revisions were recorded"
            } else {
                &self.producer
            };
            return refuse(format!(
                "this output folder was started by {maker}, and this is {}, whose tracks \
                 differ for the same frames; resuming would mix the two in one folder, so \
                 use another --out or remove it",
                crate::producer()
            ));
        }
        Ok(())
    }
}

/// Why the state could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum StateError {
    /// I/O.
    #[error("tracker state {path}: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        source: io::Error,
    },
    /// Unreadable or inconsistent content.
    #[error("tracker state {path}: {message}")]
    Corrupt {
        /// File.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The folder was started by another configuration or another output revision:
    /// resuming would mix two kinds of tracks in it. A restart cannot fix this.
    #[error("tracker state {path}: {message}")]
    Refused {
        /// File.
        path: PathBuf,
        /// What differs, and what to do.
        message: String,
    },
    /// Writing an output failed.
    #[error(transparent)]
    Export(#[from] ExportError),
}

/// `OUT/state`.
#[derive(Debug)]
pub struct StateStore {
    dir: PathBuf,
    log: File,
    log_len: u64,
}

impl StateStore {
    /// Open (creating) `out/state`; returns the committed state if there is one and the
    /// set of processed frame names. Uncommitted `processed.log` bytes are cut.
    pub fn open(out: &Path) -> Result<(Self, Option<State>, HashSet<String>), StateError> {
        let dir = out.join("state");
        let io_err = |path: &Path| {
            let path = path.to_path_buf();
            move |source| StateError::Io { path, source }
        };
        fs::create_dir_all(&dir).map_err(io_err(&dir))?;
        let state_path = dir.join("state.json");
        let state: Option<State> = match fs::read_to_string(&state_path) {
            Ok(text) => Some(
                serde_json::from_str(&text).map_err(|e| StateError::Corrupt {
                    path: state_path.clone(),
                    message: e.to_string(),
                })?,
            ),
            Err(e) if e.kind() == io::ErrorKind::NotFound => None,
            Err(e) => return Err(io_err(&state_path)(e)),
        };
        if let Some(s) = &state {
            if s.schema != STATE_SCHEMA {
                return Err(StateError::Corrupt {
                    path: state_path,
                    message: format!("schema {:?}, expected {STATE_SCHEMA:?}", s.schema),
                });
            }
        }
        let log_path = dir.join("processed.log");
        let mut log = OpenOptions::new()
            .create(true)
            .truncate(false)
            .read(true)
            .write(true)
            .open(&log_path)
            .map_err(io_err(&log_path))?;
        let committed = state.as_ref().map_or(0, |s| s.processed_len);
        let actual = log.metadata().map_err(io_err(&log_path))?.len();
        if actual < committed {
            return Err(StateError::Corrupt {
                path: log_path,
                message: format!("{actual} bytes, state records {committed}"),
            });
        }
        log.set_len(committed).map_err(io_err(&log_path))?;
        log.seek(SeekFrom::Start(0)).map_err(io_err(&log_path))?;
        let mut processed = HashSet::new();
        for line in BufReader::new(&mut log).lines() {
            let line = line.map_err(io_err(&log_path))?;
            if !line.is_empty() {
                processed.insert(line);
            }
        }
        let me = Self {
            dir,
            log,
            log_len: committed,
        };
        me.remove_unreferenced(state.as_ref());
        Ok((me, state, processed))
    }

    /// Path of a blob.
    pub fn blob_path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// Write a blob atomically (before the commit that names it).
    pub fn write_blob(&self, name: &str, bytes: &[u8]) -> Result<(), StateError> {
        Ok(write_atomic(&self.blob_path(name), bytes)?)
    }

    /// Read a blob.
    pub fn read_blob(&self, name: &str) -> Result<Vec<u8>, StateError> {
        let p = self.blob_path(name);
        fs::read(&p).map_err(|source| StateError::Io { path: p, source })
    }

    /// Commit a frame: append its name to `processed.log`, then replace `state.json`
    /// (recording the log's new length). Blobs no longer named are deleted afterwards.
    pub fn commit(&mut self, state: &mut State, frame_name: &str) -> Result<(), StateError> {
        let log_path = self.dir.join("processed.log");
        let line = format!("{frame_name}\n");
        let io_err = |source| StateError::Io {
            path: log_path.clone(),
            source,
        };
        self.log
            .seek(SeekFrom::Start(self.log_len))
            .map_err(io_err)?;
        self.log.write_all(line.as_bytes()).map_err(io_err)?;
        self.log.sync_data().map_err(io_err)?;
        state.processed_len = self.log_len + line.len() as u64;
        write_json_atomic(&self.dir.join("state.json"), state)?;
        self.log_len = state.processed_len;
        self.remove_unreferenced(Some(state));
        Ok(())
    }

    /// Delete blobs that the committed state does not name (left by a kill between a
    /// blob write and its commit, or superseded).
    fn remove_unreferenced(&self, state: Option<&State>) {
        let keep: Vec<&str> = state
            .into_iter()
            .flat_map(|s| [s.reference.as_ref(), s.previous.as_ref()])
            .flatten()
            .map(|r| r.blob.as_str())
            .collect();
        if let Ok(rd) = fs::read_dir(&self.dir) {
            for e in rd.flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                if name.ends_with(".bin") && !keep.contains(&name.as_str()) {
                    let _ = fs::remove_file(e.path());
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tracks::TrackParams;

    fn state() -> State {
        State {
            schema: STATE_SCHEMA.into(),
            config_fingerprint: "x".into(),
            output_revision: crate::OUTPUT_REVISION,
            producer: crate::producer(),
            next_frame: 0,
            good_frames: 0,
            csv_len: 0,
            processed_len: 0,
            tracks: TrackState::new(TrackParams::default()),
            reference: None,
            previous: None,
            failed: vec![],
            quality_prev: (0.0, 0),
            quality_ref: (0.0, 0),
        }
    }

    #[test]
    fn uncommitted_log_lines_and_blobs_are_dropped_on_open() {
        let d = tempfile::tempdir().unwrap();
        let (mut st, s0, p0) = StateStore::open(d.path()).unwrap();
        assert!(s0.is_none() && p0.is_empty());
        let mut s = state();
        st.write_blob("prev-0.bin", b"abc").unwrap();
        s.previous = Some(ShapeRef {
            blob: "prev-0.bin".into(),
            source: "f0.ply".into(),
        });
        s.next_frame = 1;
        st.commit(&mut s, "f0.ply").unwrap();
        // Frame 1: blob and log line written, then "killed" before state.json.
        st.write_blob("prev-1.bin", b"def").unwrap();
        let mut log = OpenOptions::new()
            .append(true)
            .open(d.path().join("state/processed.log"))
            .unwrap();
        log.write_all(b"f1.ply\n").unwrap();
        drop((st, log));
        let (st, s1, p1) = StateStore::open(d.path()).unwrap();
        assert_eq!(s1.unwrap(), s);
        assert_eq!(p1, HashSet::from(["f0.ply".to_string()]));
        assert!(st.blob_path("prev-0.bin").exists());
        assert!(!st.blob_path("prev-1.bin").exists(), "orphan blob removed");
        assert_eq!(st.read_blob("prev-0.bin").unwrap(), b"abc");
    }

    /// A restarted run continues from the saved state, so its floats must come back
    /// bit for bit (serde_json's default parser may be one ulp off; `float_roundtrip` is
    /// on for this). The kill -9 integration test once differed in the last digit of
    /// the summary's mean frame quality, a running sum saved here.
    #[test]
    fn saved_floats_come_back_bit_for_bit() {
        use rand::{Rng, SeedableRng};
        let d = tempfile::tempdir().unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for i in 0..2000 {
            let (mut st, _, _) = StateStore::open(d.path()).unwrap();
            let mut s = state();
            let x: f64 = rng.gen_range(0.0..50.0) * 10f64.powi(rng.gen_range(-20..5));
            s.quality_prev = (x, i);
            s.quality_ref = (1.0 / (x + 1.0), i);
            st.commit(&mut s, &format!("f{i}")).unwrap();
            drop(st);
            let (_, back, _) = StateStore::open(d.path()).unwrap();
            let back = back.unwrap();
            assert_eq!(back.quality_prev.0.to_bits(), x.to_bits(), "{x:e}");
            assert_eq!(
                back.quality_ref.0.to_bits(),
                (1.0 / (x + 1.0)).to_bits(),
                "{x:e}"
            );
        }
    }

    #[test]
    fn superseded_blobs_are_deleted_at_commit_and_bad_state_is_an_error() {
        let d = tempfile::tempdir().unwrap();
        let (mut st, _, _) = StateStore::open(d.path()).unwrap();
        let mut s = state();
        for f in 0..3 {
            let b = format!("prev-{f}.bin");
            st.write_blob(&b, b"x").unwrap();
            s.previous = Some(ShapeRef {
                blob: b,
                source: String::new(),
            });
            st.commit(&mut s, &format!("f{f}")).unwrap();
        }
        let bins: Vec<_> = fs::read_dir(d.path().join("state"))
            .unwrap()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().ends_with(".bin"))
            .collect();
        assert_eq!(bins.len(), 1);
        fs::write(d.path().join("state/state.json"), "{ nope").unwrap();
        let e = StateStore::open(d.path()).unwrap_err();
        assert!(e.to_string().contains("state.json"), "{e}");
    }
}
