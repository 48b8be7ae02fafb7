//! Pictures from tracker output files: a frame's `*.tracks.json` ([`FrameRecord`]) drawn
//! over its mesh, optionally beside the previous frame with match lines; the timeline and
//! stage timings of a whole run folder (`OUT/frames/*.tracks.json`).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::{
    default_camera, frame_with_tracks, pair_with_lines, stacked_timings, timeline, RenderError,
    RgbImage, StageTimings,
};
use crate::export::FrameRecord;
use crate::mesh::Mesh;

/// Read a frame record.
pub fn read_record(path: &Path) -> Result<FrameRecord, RenderError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| RenderError::Input(format!("{}: {e}", path.display())))?;
    serde_json::from_str(&text).map_err(|e| {
        RenderError::Input(format!("{}: not a frame tracks file: {e}", path.display()))
    })
}

/// Find a record's mesh: its `source` as given, else relative to the tracks file's folder
/// and its parents (the daemon writes paths as it was given them).
fn find_source(source: &str, near: &Path) -> Option<PathBuf> {
    let p = PathBuf::from(source);
    if p.exists() {
        return Some(p);
    }
    let mut dir = near.parent();
    while let Some(d) = dir {
        let q = d.join(source);
        if q.exists() {
            return Some(q);
        }
        if let Some(name) = p.file_name() {
            let q = d.join(name);
            if q.exists() {
                return Some(q);
            }
        }
        dir = d.parent();
    }
    None
}

/// Load a mesh and a map from file vertex index to mesh vertex index.
fn load_mesh(source: &str, near: &Path) -> Result<(Mesh, HashMap<u32, usize>), RenderError> {
    let path = find_source(source, near).ok_or_else(|| {
        RenderError::Input(format!(
            "the frame's mesh {source} (named in {}) is not found",
            near.display()
        ))
    })?;
    // A frame the tracker already loaded (and reported on): its clean-up is old news.
    let opts = crate::mesh::io::LoadOptions {
        report_log: crate::mesh::io::ReportLog::Stream,
        ..Default::default()
    };
    let loaded =
        crate::mesh::io::load_with(&path, &opts).map_err(|e| RenderError::Input(e.to_string()))?;
    let map = loaded
        .mesh
        .source_index
        .iter()
        .enumerate()
        .map(|(i, &s)| (s, i))
        .collect();
    Ok((loaded.mesh, map))
}

/// The picture of one frame's tracks; with `with_previous`, the previous frame (its
/// `*.tracks.json` next to this one) on the left and lines for the matches to it.
pub fn tracks_picture(
    path: &Path,
    with_previous: bool,
    width: usize,
    height: usize,
) -> Result<RgbImage, RenderError> {
    let rec = read_record(path)?;
    let (mesh, map) = load_mesh(&rec.source, path)?;
    let features: Vec<(usize, u64)> = rec
        .features
        .iter()
        .filter_map(|f| map.get(&f.vertex).map(|&v| (v, f.track)))
        .collect();
    let mut img = if !with_previous {
        frame_with_tracks(&mesh, &features, &default_camera(&mesh), width, height)?
    } else {
        let prev_source = rec.previous.as_deref().ok_or_else(|| {
            RenderError::Input(format!("{} has no previous frame", path.display()))
        })?;
        let (prev_mesh, prev_map) = load_mesh(prev_source, path)?;
        let matches: Vec<(usize, usize, u64)> = rec
            .features
            .iter()
            .filter_map(|f| {
                let pv = f.prev_vertex?;
                Some((*prev_map.get(&pv)?, *map.get(&f.vertex)?, f.track))
            })
            .collect();
        let mut img = pair_with_lines(&prev_mesh, &mesh, &matches, width, height)?;
        img.text(8, 8, "PREVIOUS", 2, [60, 60, 60]);
        img.text(width as i64 + 8, 8, "THIS FRAME", 2, [60, 60, 60]);
        img
    };
    let label = format!(
        "FRAME {}: {} FEATURES, {} LIVE TRACKS",
        rec.frame,
        rec.features.len(),
        rec.stats.live_tracks
    );
    img.text(8, img.height as i64 - 22, &label, 2, [60, 60, 60]);
    Ok(img)
}

/// All frame records of a run folder (`OUT/frames/*.tracks.json`, or `OUT` itself if it
/// holds them), in frame order.
pub fn run_records(out: &Path) -> Result<Vec<FrameRecord>, RenderError> {
    let dir = if out.join("frames").is_dir() {
        out.join("frames")
    } else {
        out.to_path_buf()
    };
    let rd = std::fs::read_dir(&dir)
        .map_err(|e| RenderError::Input(format!("{}: {e}", dir.display())))?;
    let mut recs = Vec::new();
    for e in rd.flatten() {
        let p = e.path();
        if p.file_name()
            .and_then(|n| n.to_str())
            .is_some_and(|n| n.ends_with(".tracks.json") && !n.starts_with('.'))
        {
            recs.push(read_record(&p)?);
        }
    }
    if recs.is_empty() {
        return Err(RenderError::Input(format!(
            "no *.tracks.json files in {}",
            dir.display()
        )));
    }
    recs.sort_by_key(|r| r.frame);
    Ok(recs)
}

/// The timeline of a run folder.
pub fn run_timeline(out: &Path, width: usize, height: usize) -> Result<RgbImage, RenderError> {
    let recs = run_records(out)?;
    let frames: Vec<Vec<u64>> = recs
        .iter()
        .map(|r| r.features.iter().map(|f| f.track).collect())
        .collect();
    timeline(&frames, recs[0].frame, width, height)
}

/// Stacked stage timings of a run folder.
pub fn run_timings(out: &Path, width: usize, height: usize) -> Result<RgbImage, RenderError> {
    let recs = run_records(out)?;
    let names = [
        "load",
        "operator",
        "eigen",
        "features",
        "match prev",
        "match ref",
        "tracks",
        "export",
    ];
    let t = StageTimings {
        first_frame: recs[0].frame,
        names: names.iter().map(|s| s.to_string()).collect(),
        frames: recs
            .iter()
            .map(|r| {
                let t = &r.timings_ms;
                vec![
                    t.load,
                    t.operator,
                    t.eigen,
                    t.features,
                    t.match_prev,
                    t.match_ref,
                    t.tracks,
                    t.export,
                ]
            })
            .collect(),
    };
    stacked_timings(&t, width, height)
}
