//! Pictures: shaded meshes, track dots, match lines, timeline and timing plots, PNG files.

use hkt_track::mesh::shapes;
use hkt_track::render::{self, Camera, StageTimings};

fn count(img: &render::RgbImage, c: [u8; 3]) -> usize {
    img.pixels.iter().filter(|&&p| p == c).count()
}

#[test]
fn shaded_sphere_is_lit_from_the_camera() {
    let s = shapes::icosphere(3);
    let cam = Camera::framing(&s, [0.0, 0.0, -1.0], 40.0);
    let img = render::shaded(&s, None, &cam, 80, 80);
    let bg = count(&img, render::BACKGROUND);
    // A sphere seen whole covers a disc: between 20 % and 80 % of the picture.
    assert!(bg > 80 * 80 / 5 && bg < 80 * 80 * 4 / 5, "{bg}");
    // Brightest at the centre (facing the light), darker at the rim.
    let lum = |p: [u8; 3]| p.iter().map(|&c| c as u32).sum::<u32>();
    let centre = lum(img.get(40, 40));
    let rim = (0..80)
        .map(|x| img.get(x, 40))
        .find(|&p| p != render::BACKGROUND)
        .map(lum)
        .unwrap();
    assert!(centre > rim + 60, "centre {centre} rim {rim}");
}

#[test]
fn track_dots_use_the_track_colour_and_hide_behind_surfaces() {
    let s = shapes::icosphere(3);
    let cam = Camera::framing(&s, [0.0, 0.0, -1.0], 40.0);
    // The vertex nearest the camera and the one farthest away.
    let front = (0..s.vertex_count())
        .max_by(|&a, &b| s.positions[a][2].total_cmp(&s.positions[b][2]))
        .unwrap();
    let back = (0..s.vertex_count())
        .min_by(|&a, &b| s.positions[a][2].total_cmp(&s.positions[b][2]))
        .unwrap();
    let img = render::frame_with_tracks(&s, &[(front, 7), (back, 8)], &cam, 200, 200).unwrap();
    assert!(count(&img, render::track_color(7)) > 10);
    assert_eq!(
        count(&img, render::track_color(8)),
        0,
        "hidden feature drawn"
    );
    assert!(render::frame_with_tracks(&s, &[(s.vertex_count(), 1)], &cam, 50, 50).is_err());
    assert_ne!(render::track_color(1), render::track_color(2));
}

#[test]
fn pair_picture_draws_match_lines_between_panels() {
    let s = shapes::icosphere(2);
    let front = (0..s.vertex_count())
        .max_by(|&a, &b| s.positions[a][2].total_cmp(&s.positions[b][2]))
        .unwrap();
    let img = render::pair_with_lines(&s, &s, &[(front, front, 3)], 120, 120).unwrap();
    assert_eq!((img.width, img.height), (240, 120));
    // The line crosses the gap between the two sphere pictures in the track colour.
    let c = render::track_color(3);
    let mid: Vec<[u8; 3]> = (0..120).map(|y| img.get(120, y)).collect();
    assert!(
        mid.iter()
            .any(|p| p != &render::BACKGROUND && (p[0] as i32 - c[0] as i32).abs() < 120),
        "no line at the seam"
    );
}

#[test]
fn timeline_and_timings_plots() {
    let frames: Vec<Vec<u64>> = (0..30)
        .map(|i| if i < 20 { vec![1, 2, 3] } else { vec![1, 4] })
        .collect();
    let tl = render::timeline(&frames, 0, 400, 240).unwrap();
    for id in [1, 2, 3, 4] {
        assert!(
            count(&tl, render::track_color(id)) > 20,
            "track {id} missing"
        );
    }
    assert!(render::timeline(&[], 0, 100, 100).is_err());
    let t = StageTimings {
        first_frame: 0,
        names: vec!["load".into(), "eigen".into()],
        frames: (0..10).map(|i| vec![2.0, 10.0 + i as f64]).collect(),
    };
    let img = render::stacked_timings(&t, 400, 260).unwrap();
    assert_eq!((img.width, img.height), (400, 260));
    let bad = StageTimings {
        first_frame: 0,
        names: vec!["a".into()],
        frames: vec![vec![1.0, 2.0]],
    };
    assert!(render::stacked_timings(&bad, 100, 100).is_err());
}

#[test]
fn png_files_decode_to_the_same_pixels() {
    let dir = tempfile::tempdir().unwrap();
    let mut img = render::RgbImage::new(13, 7, [1, 2, 3]);
    img.put(4, 5, [200, 100, 50]);
    let p = dir.path().join("x.png");
    render::save_png(&img, &p).unwrap();
    let dec = png::Decoder::new(std::fs::File::open(&p).unwrap());
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (13, 7));
    assert_eq!(
        &buf[(5 * 13 + 4) * 3..(5 * 13 + 4) * 3 + 3],
        &[200, 100, 50]
    );
    assert!(render::save_png(&img, &dir.path().join("no/such/dir/x.png")).is_err());
}
