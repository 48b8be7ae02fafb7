use hkt_track::mesh::dist;
use hkt_track::simulate::{Body, Motion};
fn main() {
    {
        use hkt_track::render::{self, Camera};
        let body = Body::default_body();
        let times = [0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4];
        for (name, eye, target) in [
            ("arm_front", [0.0, 0.3, 1.5], [0.0, 0.3, 0.0]),
            ("arm_back", [0.6, 0.4, -1.5], [0.15, 0.3, 0.0]),
            ("feet", [1.2, -0.5, 1.2], [0.0, -0.7, 0.0]),
            ("hand", [0.9, 0.0, 0.4], [0.22, 0.0, 0.0]),
        ] {
            let mut strip = render::RgbImage::new(300 * times.len(), 300, render::BACKGROUND);
            for (k, &t) in times.iter().enumerate() {
                let posed = body.pose(&Motion::Walk, t);
                let cam = Camera {
                    eye,
                    target,
                    up: [0.0, 1.0, 0.0],
                    fov_y_deg: if name == "hand" { 20.0 } else { 40.0 },
                };
                strip.paste(&render::shaded(&posed, None, &cam, 300, 300), k * 300, 0);
            }
            render::save_png(
                &strip,
                std::path::Path::new(&format!("/tmp/h4/pics/walk_{name}.png")),
            )
            .unwrap();
        }
    }
    let body = Body::default_body();
    let rest = body.template();
    for (motion, t) in [
        (Motion::Walk, 0.0),
        (Motion::Walk, 0.66),
        (Motion::Dance { seed: 3 }, 0.0),
        (Motion::Dance { seed: 3 }, 1.32),
    ] {
        let posed = body.pose(&motion, t);
        let mut worst = vec![];
        for f in &rest.faces {
            for k in 0..3 {
                let (a, b) = (f[k] as usize, f[(k + 1) % 3] as usize);
                let r = dist(posed.positions[a], posed.positions[b])
                    / dist(rest.positions[a], rest.positions[b]);
                worst.push((r, a));
            }
        }
        worst.sort_by(|x, y| x.0.total_cmp(&y.0));
        let lo: Vec<_> = worst[..5]
            .iter()
            .map(|(r, a)| {
                (
                    format!("{r:.2}"),
                    *a,
                    rest.positions[*a].map(|x| (x * 100.0).round() / 100.0),
                )
            })
            .collect();
        let hi: Vec<_> = worst[worst.len() - 5..]
            .iter()
            .map(|(r, a)| {
                (
                    format!("{r:.2}"),
                    *a,
                    rest.positions[*a].map(|x| (x * 100.0).round() / 100.0),
                )
            })
            .collect();
        println!("{motion:?} {t}: low {lo:?}\n   high {hi:?}");
        let below = worst.iter().filter(|x| x.0 < 0.4).count();
        println!(
            "  edges <0.4: {below} >2: {}",
            worst.iter().filter(|x| x.0 > 2.0).count()
        );
    }
}
#[allow(dead_code)]
fn closeups() {}
