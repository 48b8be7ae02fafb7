//! Plots of a run: a track timeline (which track lives in which frame) and a stacked bar
//! chart of per-frame stage timings, with axes and labels in the built-in font.

use super::{font, track_color, RenderError, RgbImage};

const INK: [u8; 3] = [40, 40, 48];
const GRID: [u8; 3] = [225, 225, 232];
const WHITE: [u8; 3] = [255, 255, 255];
/// Distinct stage colours (the "tab10" palette).
const PALETTE: [[u8; 3]; 10] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [127, 127, 127],
    [188, 189, 34],
    [23, 190, 207],
];

/// Stage timings of a run: `frames[i][s]` is the time of stage `names[s]` on frame
/// `first_frame + i`, in milliseconds.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StageTimings {
    /// Number of the first frame (axis labels).
    pub first_frame: u64,
    /// Stage names, bottom of the stack first.
    pub names: Vec<String>,
    /// Per frame, one time per stage (milliseconds).
    pub frames: Vec<Vec<f64>>,
}

/// A "nice" step (1, 2, 5 times a power of ten) giving about `n` ticks over `range`.
fn nice_step(range: f64, n: f64) -> f64 {
    if range <= 0.0 {
        return 1.0;
    }
    let raw = range / n;
    let p = 10f64.powf(raw.log10().floor());
    let m = raw / p;
    p * if m < 1.5 {
        1.0
    } else if m < 3.5 {
        2.0
    } else if m < 7.5 {
        5.0
    } else {
        10.0
    }
}

fn fmt_tick(v: f64, step: f64) -> String {
    if step >= 1.0 {
        format!("{}", v.round() as i64)
    } else {
        let d = (-step.log10().floor()) as usize;
        format!("{v:.d$}")
    }
}

/// Plot area and axes: returns (x0, y0, w, h) of the inner area.
struct Frame {
    x0: i64,
    y0: i64,
    w: i64,
    h: i64,
}

fn axes(img: &mut RgbImage, title: &str, xlabel: &str, ylabel: &str, legend_rows: i64) -> Frame {
    let s = 2;
    let (wd, ht) = (img.width as i64, img.height as i64);
    img.text(10, 8, title, s, INK);
    let left = 12 + font::width("00000", s) + 8;
    // Title, legend rows, then the y-axis label on its own row above the plot.
    let top =
        8 + font::HEIGHT * s + 10 + legend_rows * (font::HEIGHT * s + 6) + font::HEIGHT * s + 8;
    let bottom = ht - (font::HEIGHT * s * 2 + 22);
    let right = wd - 16;
    img.text(
        right - font::width(xlabel, s),
        ht - font::HEIGHT * s - 6,
        xlabel,
        s,
        INK,
    );
    img.text(10, top - font::HEIGHT * s - 4, ylabel, s, INK);
    Frame {
        x0: left,
        y0: top,
        w: (right - left).max(1),
        h: (bottom - top).max(1),
    }
}

/// Ticks under the centres of frame columns, labelled with frame numbers.
fn x_ticks(img: &mut RgbImage, fr: &Frame, n: usize, first_frame: u64) {
    let step = nice_step(n as f64, 8.0).max(1.0) as u64;
    let mut f = first_frame.div_ceil(step) * step;
    while f < first_frame + n as u64 {
        let i = (f - first_frame) as f64 + 0.5;
        let x = fr.x0 + 1 + (i / n.max(1) as f64 * fr.w as f64) as i64;
        img.fill_rect(x, fr.y0 + fr.h, 1, 5, INK);
        let label = f.to_string();
        img.text(
            x - font::width(&label, 2) / 2,
            fr.y0 + fr.h + 8,
            &label,
            2,
            INK,
        );
        f += step;
    }
}

fn y_ticks(img: &mut RgbImage, fr: &Frame, max: f64) {
    let step = nice_step(max, 5.0);
    let mut v = 0.0;
    while v <= max * 1.0001 {
        let y = fr.y0 + fr.h - (v / max * fr.h as f64) as i64;
        img.fill_rect(fr.x0, y, fr.w, 1, GRID);
        img.fill_rect(fr.x0 - 5, y, 5, 1, INK);
        let label = fmt_tick(v, step);
        img.text(
            fr.x0 - 8 - font::width(&label, 2),
            y - font::HEIGHT,
            &label,
            2,
            INK,
        );
        v += step;
    }
}

fn border(img: &mut RgbImage, fr: &Frame) {
    img.fill_rect(fr.x0, fr.y0 + fr.h, fr.w, 1, INK);
    img.fill_rect(fr.x0, fr.y0, 1, fr.h, INK);
}

/// Timeline of tracks: `frames[i]` lists the track ids observed in frame `first_frame + i`.
/// Each track is a row (ordered by first appearance) coloured by its id; a gap in a row is
/// a frame where the track was not seen.
pub fn timeline(
    frames: &[Vec<u64>],
    first_frame: u64,
    width: usize,
    height: usize,
) -> Result<RgbImage, RenderError> {
    if frames.is_empty() {
        return Err(RenderError::Input("timeline of zero frames".into()));
    }
    let mut order: Vec<u64> = Vec::new();
    let mut row_of = std::collections::HashMap::new();
    for ids in frames {
        for &id in ids {
            row_of.entry(id).or_insert_with(|| {
                order.push(id);
                order.len() - 1
            });
        }
    }
    let mut img = RgbImage::new(width, height, WHITE);
    let title = format!(
        "TRACKS BY FRAME: {} TRACKS, {} FRAMES",
        order.len(),
        frames.len()
    );
    let fr = axes(&mut img, &title, "FRAME", "TRACK (BY BIRTH)", 0);
    let rows = order.len().max(1) as f64;
    let n = frames.len();
    for (i, ids) in frames.iter().enumerate() {
        let xa = fr.x0 + 1 + (i as f64 / n as f64 * fr.w as f64) as i64;
        let xb = fr.x0 + 1 + ((i + 1) as f64 / n as f64 * fr.w as f64) as i64;
        for id in ids {
            let r = row_of[id] as f64;
            let ya = fr.y0 + (r / rows * fr.h as f64) as i64;
            let yb = fr.y0 + ((r + 1.0) / rows * fr.h as f64) as i64;
            img.fill_rect(xa, ya, (xb - xa).max(1), (yb - ya).max(1), track_color(*id));
        }
    }
    border(&mut img, &fr);
    x_ticks(&mut img, &fr, n, first_frame);
    Ok(img)
}

/// Stacked per-stage timings per frame (one bar per frame, stages stacked bottom-up in the
/// order given), with a legend and the median total.
pub fn stacked_timings(
    t: &StageTimings,
    width: usize,
    height: usize,
) -> Result<RgbImage, RenderError> {
    if t.frames.is_empty() || t.names.is_empty() {
        return Err(RenderError::Input(
            "timings need at least one frame and one stage".into(),
        ));
    }
    if let Some(i) = t.frames.iter().position(|f| f.len() != t.names.len()) {
        return Err(RenderError::Input(format!(
            "frame {i} has {} stage times, expected {}",
            t.frames[i].len(),
            t.names.len()
        )));
    }
    let mut totals: Vec<f64> = t
        .frames
        .iter()
        .map(|f| f.iter().map(|v| v.max(0.0)).sum())
        .collect();
    let max = totals.iter().cloned().fold(0.0, f64::max).max(1e-9);
    totals.sort_by(|a, b| a.total_cmp(b));
    let median = totals[totals.len() / 2];
    let mut img = RgbImage::new(width, height, WHITE);
    let title = format!("TIME PER FRAME BY STAGE (MEDIAN TOTAL {median:.1} MS)");
    // Legend rows: as many names per row as fit.
    let s = 2;
    let mut legend: Vec<Vec<usize>> = vec![vec![]];
    let mut used = 10;
    for (k, name) in t.names.iter().enumerate() {
        let w = 18 + font::width(name, s) + 14;
        if used + w > width as i64 - 10 && !legend.last().unwrap().is_empty() {
            legend.push(vec![]);
            used = 10;
        }
        legend.last_mut().unwrap().push(k);
        used += w;
    }
    let fr = axes(&mut img, &title, "FRAME", "MS", legend.len() as i64);
    let colors: Vec<[u8; 3]> = (0..t.names.len())
        .map(|k| PALETTE[k % PALETTE.len()])
        .collect();
    for (r, row) in legend.iter().enumerate() {
        let y = 8 + font::HEIGHT * s + 10 + r as i64 * (font::HEIGHT * s + 6);
        let mut x = 10;
        for &k in row {
            img.fill_rect(x, y, 14, 14, colors[k]);
            img.text(x + 18, y, &t.names[k], s, INK);
            x += 18 + font::width(&t.names[k], s) + 14;
        }
    }
    y_ticks(&mut img, &fr, max);
    let n = t.frames.len();
    for (i, f) in t.frames.iter().enumerate() {
        let xa = fr.x0 + 1 + (i as f64 / n as f64 * fr.w as f64) as i64;
        let xb = fr.x0 + 1 + ((i + 1) as f64 / n as f64 * fr.w as f64) as i64;
        let bw = ((xb - xa) as f64 * 0.8).max(1.0) as i64;
        let mut acc = 0.0;
        for (k, v) in f.iter().enumerate() {
            let ya = fr.y0 + fr.h - ((acc + v.max(0.0)) / max * fr.h as f64) as i64;
            let yb = fr.y0 + fr.h - (acc / max * fr.h as f64) as i64;
            img.fill_rect(xa, ya, bw, (yb - ya).max(0), colors[k]);
            acc += v.max(0.0);
        }
    }
    border(&mut img, &fr);
    x_ticks(&mut img, &fr, n, t.first_frame);
    Ok(img)
}
